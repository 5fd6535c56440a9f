"""voroskel: the 3D Voronoi-based skeleton and its ridges and ravines.

A reference implementation of Yoshizawa, Belyaev and Seidel, "A 3D Voronoi-based
Skeleton and Associated Surface Features", Pacific Graphics 2002.

>>> import voroskel
>>> result = voroskel.extract("mesh.off")            # doctest: +SKIP
>>> result.summary()["features"]                      # doctest: +SKIP

The parameters and errors are imported at once; the functions that need the geometry
libraries (numpy, scipy, libigl, OpenMesh) are loaded on first use, so that
``import voroskel.cli`` and ``voroskel --help`` stay fast.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from voroskel._version import __version__
from voroskel.errors import (
    DegenerateInputError,
    InputError,
    MeshReadError,
    OutputError,
    VoroskelError,
)
from voroskel.params import Params

#: Public names loaded on first access, and the module that defines each.
_LAZY = {
    "extract": "voroskel.pipeline",
    "Result": "voroskel.result",
    "SkeletonResult": "voroskel.result",
    "load_mesh": "voroskel.mesh",
    "read_mesh_arrays": "voroskel.mesh",
    "write_outputs": "voroskel.output",
}

__all__ = [
    "DegenerateInputError",
    "InputError",
    "MeshReadError",
    "OutputError",
    "Params",
    "Result",
    "SkeletonResult",
    "VoroskelError",
    "__version__",
    "extract",
    "load_mesh",
    "read_mesh_arrays",
    "write_outputs",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    if not name.startswith("_") and importlib.util.find_spec(f"voroskel.{name}") is not None:
        return importlib.import_module(f"voroskel.{name}")  # voroskel.mesh, voroskel.datasets
    raise AttributeError(f"module 'voroskel' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
