"""voroskel: the 3D Voronoi-based skeleton and its ridges and ravines.

A reference implementation of Yoshizawa, Belyaev and Seidel, "A 3D Voronoi-based
Skeleton and Associated Surface Features", Pacific Graphics 2002.

>>> import voroskel
>>> result = voroskel.extract("mesh.off")            # doctest: +SKIP
>>> result.summary()["features"]                      # doctest: +SKIP
"""

from voroskel.errors import InputError, MeshReadError, VoroskelError
from voroskel.io import load_mesh, read_mesh_arrays
from voroskel.output import write_outputs
from voroskel.params import Params
from voroskel.pipeline import Result, SkeletonResult, extract

__version__ = "0.1.0"

__all__ = [
    "InputError",
    "MeshReadError",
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
