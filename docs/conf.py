"""Sphinx configuration of the voroskel documentation.

Build (offline, warnings as errors) from the repository root::

    python -m sphinx -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS))

import build_pages  # noqa: E402  (needs the path above)

import voroskel  # noqa: E402

# The API pages and the "Reproduce the paper" page are generated from the code and
# the committed outputs of ``python -m paper_figures`` before every build.
build_pages.main()

project = "voroskel"
author = "voroskel developers"
copyright = "voroskel developers, MIT license"
release = voroskel.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "api/modules.txt"]

# numpy-style docstrings
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
# "Attributes" sections of dataclasses as :ivar: fields: autodoc documents the fields
# themselves, and ``.. attribute::`` directives from napoleon would describe them twice.
napoleon_use_ivar = True

autodoc_member_order = "bysource"
autodoc_typehints = "description"
# list in "Parameters" only what the docstring documents (dataclass __init__ signatures
# would otherwise add an empty entry per field)
autodoc_typehints_description_target = "documented"
autodoc_default_options = {"undoc-members": False}
autosummary_generate = False

# Markdown: heading anchors so "#fig-12-..." links of the included pages resolve.
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

# keep "--option" and quotes as typed (command-line options appear in the text)
smartquotes = False

nitpicky = False
# Numpy docstrings give types in words ("arrays", "V, F"); the Python domain tries to
# link them and warns when a word names attributes of several classes (``Result.arrays``
# and ``SkeletonResult.arrays``). Such words stay plain text; only this ambiguity
# warning is silenced, every other warning fails the build.
suppress_warnings = ["ref.python"]



def _escape(text: str) -> str:
    """Plain text as reST: the inline-markup characters taken literally."""
    for ch in ("\\", "*", "`", "|", "_"):
        text = text.replace(ch, "\\" + ch)
    return text


def _field_help(app, what, name, obj, options, lines):
    """List a dataclass's fields with their ``help`` metadata (``voroskel.Params``).

    The help text of each parameter lives in the field's metadata, where the command
    line reads it; shown here too, the reference and ``voroskel extract --help`` agree.
    """
    import dataclasses

    if what != "class" or not dataclasses.is_dataclass(obj):
        return
    documented = [f for f in dataclasses.fields(obj) if "help" in f.metadata]
    if not documented:
        return
    lines += ["", ".. rubric:: Fields", ""]
    for f in documented:
        default = "" if f.default is dataclasses.MISSING else f"default ``{f.default!r}``"
        section = f.metadata.get("section")
        where = f"paper section {_escape(str(section))}" if section else ""
        note = "; ".join(x for x in (default, where) if x)
        lines += [f"``{f.name}``" + (f" ({note})" if note else ""),
                  "   " + _escape(f.metadata["help"]), ""]


def setup(app):
    app.connect("autodoc-process-docstring", _field_help)


html_theme = "alabaster"
html_title = f"voroskel {release}"
html_static_path: list[str] = []
