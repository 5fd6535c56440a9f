"""Shared fixtures: the real-mesh data folder and small generated meshes."""

from __future__ import annotations

import os
from pathlib import Path

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--data", default=None,
                     help="folder of the real test meshes (default: $VOROSKEL_DATA)")


@pytest.fixture(scope="session")
def data_dir(request: pytest.FixtureRequest) -> Path:
    """The data folder of real meshes; tests that need it skip when it is not given."""
    d = request.config.getoption("--data") or os.environ.get("VOROSKEL_DATA")
    if not d:
        pytest.skip("no data folder: pass --data DIR or set VOROSKEL_DATA")
    p = Path(d)
    if not p.is_dir():
        pytest.fail(f"data folder {p} does not exist")
    return p
