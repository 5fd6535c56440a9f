"""The gallery page: every figure with its caption, parameters and numbers."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from paper_figures import SKIPPED


def fmt(v: Any) -> str:
    """A number as the gallery shows it: thousands separators, 4 significant digits."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return f"{v:,}"
    if isinstance(v, float):
        a = abs(v)
        if a == 0:
            return "0"
        if a >= 1000:
            return f"{v:,.0f}"
        return f"{v:.4g}" if a >= 1e-3 else f"{v:.3g}"
    if v is None:
        return "-"
    return str(v)


def _params_line(params: dict[str, Any]) -> str:
    if not params:
        return ""
    if all(isinstance(v, dict) for v in params.values()):
        return "<br>".join(f"*{k}*: " + ", ".join(f"`{kk}={fmt(vv)}`" for kk, vv in v.items())
                           for k, v in params.items())
    return ", ".join(f"`{k}={fmt(v)}`" for k, v in params.items())


def load_records(folder: Path) -> list[dict[str, Any]]:
    """Every figure record (``fig*.json``) in a folder."""
    return [json.loads(p.read_text(encoding="utf-8")) for p in sorted(folder.glob("fig*.json"))]


#: The command the gallery page names as the way to regenerate it.
COMMAND = ".venv/bin/python -m paper_figures --data DIR"


def write_gallery(records: Sequence[dict[str, Any]], path: Path, images: Path,
                  command: str = COMMAND) -> Path:
    """Write the gallery page ``path`` with the images of folder ``images`` embedded.

    Parameters
    ----------
    records : sequence of dict
        What the figure scripts returned (``id``, ``number``, ``title``, ``caption``,
        ``image``, ``params``, ``numbers``).
    path : Path
        The Markdown file to write.
    images : Path
        Folder of the PNGs; linked relative to ``path``.
    command : str
        The command shown as the way to regenerate the page.
    """
    rel = Path(os.path.relpath(images, path.parent)).as_posix()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(gallery_text(records, rel, command), encoding="utf-8")
    return path


def gallery_text(records: Sequence[dict[str, Any]], rel: str, command: str = COMMAND) -> str:
    """The Markdown of the gallery page, its images linked under the relative folder ``rel``.

    What :func:`write_gallery` writes; a test compares it with the committed page.
    """
    entries: list[tuple[int, str]] = []
    index = []
    for rec in records:
        n = rec["number"]
        lines = [f"## Fig. {n}: {rec['title']}", "",
                 f"![Fig. {n}]({rel}/{rec['image']})", "",
                 f"**Fig. {n}.** {rec['caption']}", ""]
        p = _params_line(rec.get("params", {}))
        if p:
            lines += [f"**Parameters:** {p}", ""]
        nums = rec.get("numbers", {})
        if nums:
            lines += ["| measured | value |", "|---|---|"]
            lines += [f"| {k} | {fmt(v)} |" for k, v in nums.items()]
            lines.append("")
        entries.append((n, "\n".join(lines)))
        index.append((n, f"| [{n}](#{_anchor(f'Fig. {n}: ' + rec['title'])}) | {rec['title']} | "
                         f"`{rec['image']}` |"))
    for n, reason in SKIPPED.items():
        entries.append((n, f"## Fig. {n}: skipped\n\n{reason}\n"))
        index.append((n, f"| [{n}](#{_anchor(f'Fig. {n}: skipped')}) | skipped: Crust "
                         "reconstruction (rejected by the paper) | - |"))
    entries.sort(key=lambda e: e[0])
    index.sort(key=lambda e: e[0])
    head = [
        "# The paper's figures, regenerated",
        "",
        "Yoshizawa, Belyaev, Seidel, *A 3D Voronoi-based Skeleton and Associated Surface "
        "Features*, Pacific Graphics 2002, redone with voroskel on real data. Figure "
        "numbers are the paper's. Every image and number on this page is made by",
        "",
        "```bash",
        command,
        "```",
        "",
        "run from the repository root (the data folder holds the meshes listed in its "
        "`SOURCES.md`; they are not part of this repository). It takes under half a "
        "minute on two cores and remakes the PNGs, one JSON file of numbers per figure "
        "(`images/figNN.json`) and this page, identically from run to run. "
        "`--only fig12 fig14` remakes some figures (the page is rebuilt from all the "
        "JSON files); `--out DIR` writes elsewhere. One script per figure: "
        "`paper_figures/figNN_*.py`, each with `make(ctx)`; shared rendering and "
        "cached pipeline runs in `paper_figures/common.py`. This page is generated: "
        "edit the scripts, not the page.",
        "",
        "| Fig. | content | image |",
        "|---|---|---|",
        *[line for _, line in index],
        "",
    ]
    return "\n".join(head) + "\n" + "\n".join(e for _, e in entries)


def _anchor(title: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    keep = "".join(ch for ch in title.lower() if ch.isalnum() or ch in " -")
    return keep.replace(" ", "-")
