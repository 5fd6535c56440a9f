"""Mesh input and output, one module per job.

* :mod:`voroskel.mesh.read`: mesh files as stored (:func:`read_mesh_arrays`, PLY elements).
* :mod:`voroskel.mesh.repair`: checks and repairs (:func:`repair_mesh`), and
  :func:`load_mesh` (read, repair, build a ``TriMesh``).
* :mod:`voroskel.mesh.adapters`: any accepted mesh kind to arrays (:func:`as_arrays`) and
  to OpenMesh (:func:`mesh_from_arrays`).
* :mod:`voroskel.mesh.write`: PLY, OBJ polylines (written and read back) and JSON, all
  written atomically.

Every public name of those modules is also reachable here (``voroskel.mesh.load_mesh``),
loaded on first use so that importing one light module (the command line needs only
the suffix list and the atomic writer) does not load libigl or OpenMesh.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "SUPPORTED_SUFFIXES": "read", "read_mesh_arrays": "read", "read_ply_elements": "read",
    "MeshReport": "repair", "repair_mesh": "repair", "merge_close_vertices": "repair",
    "load_mesh": "repair",
    "as_arrays": "adapters", "check_arrays": "adapters", "mesh_from_arrays": "adapters",
    "mesh_arrays": "adapters",
    "atomic_write": "write", "write_ply": "write", "write_polylines_obj": "write",
    "read_polylines_obj": "write", "write_json": "write",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        value = getattr(importlib.import_module(f"voroskel.mesh.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'voroskel.mesh' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
