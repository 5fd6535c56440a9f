"""Generate the pages of the documentation that come from the code and its outputs.

Run by ``docs/conf.py`` before every build (and runnable on its own)::

    python docs/build_pages.py

It writes, inside ``docs/`` (all listed in ``.gitignore``):

- ``api/<module>.rst``: one ``automodule`` page per public module of ``voroskel``
  that exists in the source tree (found by walking the package, so modules added
  later appear without editing this file), and ``api/modules.txt`` with their names;
- ``api.rst``: the API index (an ``autosummary`` table of those modules);
- ``reproduce.md``: the "Reproduce the paper" page, built from the committed
  outputs of ``python -m paper_figures``: every ``paper_figures/images/figNN.json``
  (caption, parameters, measured numbers) with its PNG embedded;
- ``comparison.md``: the "Compare with curvature ridges" page, from
  ``analysis/results/comparison.md`` and its plots;
- ``cli.md``: the command line, every subcommand and option, from the parser itself;
- ``usage.md``: outputs, what each reader keeps, accepted and refused inputs, batch
  and view, taken from the README's sections (one text, two places);
- ``walkthrough.md``: the pipeline notebook, executed at build time (nbclient) with
  its printed results and figures, when nbclient is installed.
"""

from __future__ import annotations

import json
import pkgutil
import re
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
FIGURES = ROOT / "paper_figures" / "images"
API = DOCS / "api"
COMPARISON = ROOT / "analysis" / "results" / "comparison.md"

#: Modules of the package that are not part of the public reference.
PRIVATE = ("_",)


def public_modules() -> list[str]:
    """Every public module of ``voroskel`` present in the source tree, package first."""
    pkg = ROOT / "voroskel"
    names = ["voroskel"]
    for info in pkgutil.walk_packages([str(pkg)], prefix="voroskel."):
        if any(part.startswith(PRIVATE) for part in info.name.split(".")[1:]):
            continue
        names.append(info.name)
    return sorted(set(names), key=lambda n: (n != "voroskel", n))


def _module_page(name: str) -> str:
    title = f"``{name}``"
    lines = [title, "=" * len(title), ""]
    if name == "voroskel":
        # The package re-exports objects documented in their own modules: show its
        # docstring and the list of names only, to avoid describing them twice.
        lines += [f".. automodule:: {name}", "   :no-members:", ""]
    else:
        lines += [f".. automodule:: {name}", "   :members:", "   :show-inheritance:", ""]
    return "\n".join(lines)


def write_api(names: list[str]) -> None:
    """Write ``api/<module>.rst`` for each module and drop pages of vanished ones."""
    API.mkdir(exist_ok=True)
    wanted = {f"{n}.rst" for n in names}
    for old in API.glob("*.rst"):
        if old.name not in wanted:
            old.unlink()
    for n in names:
        _write_if_changed(API / f"{n}.rst", _module_page(n))
    _write_if_changed(API / "modules.txt", "\n".join(names) + "\n")
    _write_if_changed(DOCS / "api.rst", api_index(names))


def api_index(names: list[str]) -> str:
    """The API reference's index: a summary table of every module and their pages."""
    lines = [
        "API reference",
        "=============",
        "",
        "Generated from the docstrings (numpy style) of every public module of",
        "``voroskel``. Each stage of the method is a plain function of its own module;",
        ":func:`voroskel.pipeline.extract` runs them all.",
        "",
        ".. autosummary::",
        "",
    ]
    lines += [f"   {n}" for n in names]
    lines += ["", ".. toctree::", "   :maxdepth: 1", "   :hidden:", ""]
    lines += [f"   api/{n}" for n in names]
    return "\n".join(lines) + "\n"


def _from_paper_figures(module: str, name: str) -> Any:
    """``name`` from ``paper_figures.<module>`` (the repository root on the path)."""
    import importlib
    import sys

    sys.path.insert(0, str(ROOT))
    try:
        return getattr(importlib.import_module(f"paper_figures{module}"), name)
    finally:
        sys.path.remove(str(ROOT))


def fmt(v: Any) -> str:
    """A number exactly as the figure gallery shows it (``paper_figures.gallery.fmt``)."""
    return _from_paper_figures(".gallery", "fmt")(v)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _params(params: dict[str, Any]) -> list[str]:
    if not params:
        return []
    if all(isinstance(v, dict) for v in params.values()):
        parts = ["; ".join([f"*{k}*: " + ", ".join(f"`{kk}={fmt(vv)}`" for kk, vv in v.items())
                            for k, v in params.items()])]
    else:
        parts = [", ".join(f"`{k}={fmt(v)}`" for k, v in params.items())]
    return [f"**Parameters:** {parts[0]}", ""]


def load_records(folder: Path = FIGURES) -> list[dict[str, Any]]:
    """Every figure record ``figNN.json`` of the figure command, by figure number."""
    recs = [json.loads(p.read_text(encoding="utf-8")) for p in sorted(folder.glob("fig*.json"))]
    return sorted(recs, key=lambda r: r["number"])


def _skipped() -> dict[int, str]:
    """The figures the command deliberately does not make, with the reason."""
    try:
        return dict(_from_paper_figures("", "SKIPPED"))
    except ImportError:
        return {}


def reproduce_page(records: list[dict[str, Any]]) -> str:
    """The Markdown (MyST) text of the "Reproduce the paper" page."""
    rel = "../paper_figures/images"
    out = [
        "# Reproduce the paper",
        "",
        "Every figure of Yoshizawa, Belyaev and Seidel (Pacific Graphics 2002) that shows a",
        "result is regenerated from real data by one command, run from the repository root",
        "with the folder of meshes (the mannequin head, the Stanford bunny, ...):",
        "",
        "```bash",
        ".venv/bin/python -m paper_figures --data DIR",
        "```",
        "",
        "It takes under half a minute on two cores and writes one PNG and one JSON file of",
        "numbers per figure to `paper_figures/images/`. This page is generated from those",
        "committed files by `docs/build_pages.py` at every documentation build: the images",
        "and numbers below are exactly what the command produced. `--only fig12 fig14`",
        "remakes some figures; the scripts are `paper_figures/figNN_*.py`.",
        "",
        f"{len(records)} figures:",
        "",
        "| Fig. | content | image |",
        "|---|---|---|",
    ]
    for r in records:
        out.append(f"| {r['number']} | {_cell(r['title'])} | `{r['image']}` |")
    out.append("")
    for _n, why in sorted(_skipped().items()):
        out += [f"{why}", ""]
    for r in records:
        n = r["number"]
        out += [f"## Fig. {n}: {r['title']}", "", f"![Fig. {n}]({rel}/{r['image']})", "",
                f"**Fig. {n}.** {r['caption']}", ""]
        out += _params(r.get("params", {}))
        nums = r.get("numbers", {})
        if nums:
            out += ["| measured | value |", "|---|---|"]
            out += [f"| {_cell(str(k))} | {_cell(fmt(v))} |" for k, v in nums.items()]
            out.append("")
    return "\n".join(out)


def comparison_page(source: Path = COMPARISON) -> str:
    """The "Compare with curvature ridges" page from ``analysis/results/comparison.md``.

    The report is taken unchanged except for three rewrites that make it a page of the
    site: a page title of its own (its headings move one level down), images linked
    from the results folder, and links to other result files (plots, CSV, JSON) turned
    into downloads.
    """
    folder = "../" + source.parent.relative_to(ROOT).as_posix()
    text = source.read_text(encoding="utf-8")

    def local(target: str) -> bool:
        return not re.match(r"^([a-z]+:|#|/)", target)

    def image(m: re.Match[str]) -> str:
        alt, target = m.group(1), m.group(2)
        return f"![{alt}]({folder}/{target})" if local(target) else m.group(0)

    def link(m: re.Match[str]) -> str:
        label, target = m.group(1), m.group(2)
        if not local(target) or (target.endswith(".md") and (DOCS / target).exists()):
            return m.group(0)  # a page of the site; other reports are downloads
        return f"{{download}}`{label} <{folder}/{target}>`"

    text = re.sub(r"!\[([^\]]*)\]\(([^)\s]+)\)", image, text)
    text = re.sub(r"(?<![!\]])\[([^\]]+)\]\(([^)\s]+)\)", link, text)
    text = re.sub(r"^(#+) ", r"#\1 ", text, flags=re.M)
    head = [
        "# Compare with curvature ridges",
        "",
        f"This page is `{source.relative_to(ROOT).as_posix()}`, the report written by",
        "`python -m analysis.compare --data DIR` (protocol in `analysis/compare.py`,",
        "metrics in `voroskel/datasets/metrics.py`, ground truths in "
        "`voroskel/datasets/truth.py`; the",
        "baseline detectors are {mod}`voroskel.baselines`), regenerated into this site",
        "by `docs/build_pages.py` at every build.",
        "",
    ]
    return "\n".join(head) + "\n" + text


def _write_if_changed(path: Path, text: str) -> None:
    # Unchanged sources keep their time stamp, so incremental builds stay incremental.
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def cli_page() -> str:
    """Every subcommand of ``voroskel`` with its full ``--help``, from the parser."""
    import argparse

    from voroskel.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = ["# Command line", "",
           "Generated from the parser by `docs/build_pages.py`: what `voroskel COMMAND "
           "--help` prints. `python -m voroskel` is the same command.", "",
           "```text", parser.format_help().rstrip(), "```", ""]
    for name, p in sub.choices.items():
        out += [f"## `voroskel {name}`", "", "```text", p.format_help().rstrip(), "```", ""]
    return "\n".join(out)


#: README sections copied into the usage page, in this order.
USAGE_SECTIONS = ("Use", "Outputs", "What input voroskel accepts, repairs and refuses")


def usage_page(readme: Path = ROOT / "README.md") -> str:
    """The README's sections on use, outputs and inputs, as one page of the site."""
    text = readme.read_text(encoding="utf-8")
    parts = re.split(r"^## ", text, flags=re.M)
    by_title = {p.split("\n", 1)[0].strip(): p.split("\n", 1)[1] for p in parts[1:]}
    out = ["# Using voroskel", "",
           "These sections are the README's, copied by `docs/build_pages.py`.", ""]
    for title in USAGE_SECTIONS:
        body = by_title[title]
        # links into the repository become its paths (the site holds only its pages)
        body = re.sub(r"(?<!!)\[([^\]]+)\]\((?!https?:)([^)#]+)\)",
                      lambda m: f"{m.group(1)} (`{m.group(2)}`)", body)
        body = re.sub(r"!\[([^\]]*)\]\((?!https?:)([^)]+)\)",
                      lambda m: f"![{m.group(1)}](../{m.group(2)})", body)
        out += [f"## {title}", "", body.strip(), ""]
    return "\n".join(out)


NOTEBOOK = ROOT / "notebooks" / "pipeline_walkthrough.ipynb"
NOTEBOOK_OUT = DOCS / "walkthrough"
#: The line the probe cell prints: what the notebook loaded, as JSON.
SHAPE_MARK = "walkthrough-shape:"
#: A cell run after the notebook's own, in its kernel: the mesh its cells loaded
#: (``name``, ``path``, ``V0``, ``F0``, set by its loading cell), so the page can say
#: which it was. A notebook without those names fails the build here, loudly.
PROBE = f"""import json as _json, os as _os
print({SHAPE_MARK!r}, _json.dumps({{
    "name": str(name), "vertices": int(len(V0)), "triangles": int(len(F0)),
    "file": str(path) if path is not None and path.is_file() else None,
    "data": _os.environ.get("VOROSKEL_DATA")}}))"""


def shape_note(shape: dict[str, Any]) -> tuple[str, str]:
    """The page title's tail and the sentence naming the mesh the notebook ran on.

    ``shape`` is what the probe cell printed: ``name``, ``vertices``, ``triangles``,
    ``file`` (the file it read, None for a built-in shape) and ``data`` (the
    ``VOROSKEL_DATA`` the kernel saw, or None).
    """
    name = shape["name"]
    size = f"{shape['vertices']:,} vertices, {shape['triangles']:,} triangles"
    if shape.get("file"):
        return (f"on `{name}`",
                f"It ran on `{name}`, read from the data folder `$VOROSKEL_DATA` ({size}).")
    why = ("`$VOROSKEL_DATA` was not set" if not shape.get("data") else
           f"`$VOROSKEL_DATA` ({shape['data']}) holds no mesh it reads")
    return (f"on `{name}`",
            f"It ran on `{name}`, a built-in shape ({size}), not on the mesh the text "
            f"describes: {why}. The numbers and figures below are that shape's; build "
            "with `VOROSKEL_DATA=DIR` (the folder of the test meshes) for those.")


def _run_notebook(nb: Any) -> dict[str, Any]:
    """Execute ``nb`` in place with the probe cell; the probe's record (the cell removed)."""
    import nbclient
    import nbformat

    nb.cells.append(nbformat.v4.new_code_cell(PROBE))
    from voroskel.mesh.cstreams import silenced_c_output

    try:  # the kernel's own log lines are not the build's (errors raise anyway)
        with silenced_c_output():
            nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                                    resources={"metadata": {"path": str(ROOT)}}).execute()
    finally:
        probe = nb.cells.pop()
    for o in probe.get("outputs", []):
        for line in o.get("text", "").splitlines():
            if line.startswith(SHAPE_MARK):
                return json.loads(line[len(SHAPE_MARK):])
    raise RuntimeError(f"the walkthrough notebook printed no {SHAPE_MARK} line")


def walkthrough_page(notebook: Path = NOTEBOOK) -> str | None:
    """The notebook run top to bottom, as a page with its outputs (None: no nbclient).

    The page's title and first line name the mesh the notebook actually loaded (read
    from its kernel after the run): the built-in demo shape when ``VOROSKEL_DATA`` is
    not set, whatever the notebook's own title says.
    """
    try:
        import nbclient  # noqa: F401  (only whether it is installed)
        import nbformat
    except ImportError:
        return None
    import base64
    import os

    nb = nbformat.read(notebook, as_version=4)
    env_path = os.environ.get("PYTHONPATH", "")
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env_path]))
    os.environ.setdefault("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    try:
        shape = _run_notebook(nb)
    finally:
        os.environ["PYTHONPATH"] = env_path
    NOTEBOOK_OUT.mkdir(exist_ok=True)
    title, ran_on = shape_note(shape)
    try:
        where = notebook.resolve().relative_to(ROOT).as_posix()
    except ValueError:  # a notebook outside the repository
        where = notebook.name
    out = [f"# Walkthrough: the pipeline stage by stage, {title}", "",
           f"`{where}`, executed when this site was built. {ran_on}", ""]
    k = 0
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            text = cell.source
            if i == 0:  # the notebook's own title: the page's names the mesh it ran on
                text = re.sub(r"\A# [^\n]*\n*", "", text)
            # its sections (##) are the page's; any other top heading goes under the title
            out += [re.sub(r"^# ", "## ", text, flags=re.M), ""]
            continue
        out += ["```python", cell.source, "```", ""]
        for o in cell.get("outputs", []):
            if o.output_type == "stream":
                out += ["```text", o.text.rstrip(), "```", ""]
            elif "image/png" in o.get("data", {}):
                k += 1
                name = f"cell{k:02d}.png"
                _write_bytes_if_changed(NOTEBOOK_OUT / name,
                                        base64.b64decode(o["data"]["image/png"]))
                out += [f"![output {k}](walkthrough/{name})", ""]
            elif "text/plain" in o.get("data", {}):
                out += ["```text", o["data"]["text/plain"].rstrip(), "```", ""]
    return "\n".join(out)


def _write_bytes_if_changed(path: Path, data: bytes) -> None:
    if not path.exists() or path.read_bytes() != data:
        path.write_bytes(data)


def main() -> None:
    """Write every generated page."""
    write_api(public_modules())
    _write_if_changed(DOCS / "reproduce.md", reproduce_page(load_records()))
    _write_if_changed(DOCS / "comparison.md", comparison_page())
    _write_if_changed(DOCS / "cli.md", cli_page())
    _write_if_changed(DOCS / "usage.md", usage_page())
    page = walkthrough_page()
    if page is None:
        page = ("# Walkthrough\n\nInstall the `notebook` extra to render "
                "`notebooks/pipeline_walkthrough.ipynb` here at build time.\n")
    _write_if_changed(DOCS / "walkthrough.md", page)


if __name__ == "__main__":
    main()
