"""The examples in the docstrings run and print what they say."""

from __future__ import annotations

import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import voroskel

ROOT = Path(__file__).resolve().parent.parent


def _modules_with_examples() -> list[str]:
    names = ["voroskel"]
    for info in pkgutil.walk_packages([str(ROOT / "voroskel")], prefix="voroskel."):
        if info.name.split(".")[-1] == "__main__":
            continue  # running it would run the command
        names.append(info.name)
    out = []
    for name in names:
        path = ROOT / Path(*name.split("."))
        source = path.with_suffix(".py") if path.with_suffix(".py").is_file() \
            else path / "__init__.py"
        if not source.is_file():  # a compiled extension (voroskel._kernels)
            continue
        if ">>>" in source.read_text():
            out.append(name)
    return out


MODULES = _modules_with_examples()


def test_the_examples_are_found() -> None:
    assert {"voroskel", "voroskel.pipeline", "voroskel.skeleton.sharpness"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0 or name == voroskel.__name__  # the package's are skipped
