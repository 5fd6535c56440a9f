"""The Delaunay backends: one registry, read by the parameters, the CLI, the benchmark.

A backend takes the (n, 3) points and returns a
:class:`voroskel.skeleton.voronoi.Tetrahedralization`. Each is one record of :data:`BACKENDS`;
the function itself is named by ``"module:function"`` and imported only when the
backend runs, so reading the registry (``voroskel --help``) loads no geometry library.
Adding a backend is one module with its function and one entry here.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from voroskel.errors import InputError


@dataclass(frozen=True)
class Backend:
    """One Delaunay tetrahedralization backend.

    Attributes
    ----------
    name : str
        The value of ``--backend``.
    function : str
        ``"module:function"`` of the backend, ``(points) -> Tetrahedralization``.
    requires : str or None
        Import name of the optional package it needs (None: always installed).
    install : str
        How to install that package.
    exact : bool
        Exact predicates: every returned tetrahedron is Delaunay. Otherwise the chosen
        poles are re-checked to be empty-ball circumcenters.
    summary : str
        One sentence for the help text and the docs.
    imports : tuple of str
        The modules the function imports when it runs (its geometry library): the
        Delaunay worker (:mod:`voroskel._native.delaunay_worker`) imports them as it
        starts, while the caller is still reading the mesh.
    bytes_per_vertex : dict
        Peak resident bytes per surface vertex of a whole run with this backend, by
        method (``"paper"``, ``"robust"``: the Delaunay worker's own peak included),
        measured; with :data:`BASE_BYTES` it estimates what a run will need before it
        starts (:func:`voroskel.pipeline.check_memory`).
    """

    name: str
    function: str
    requires: str | None
    install: str
    exact: bool
    summary: str
    imports: tuple[str, ...] = ()
    bytes_per_vertex: dict[str, int] = dataclasses.field(default_factory=dict)

    def available(self) -> bool:
        """True when the package it needs is installed."""
        return self.requires is None or importlib.util.find_spec(self.requires) is not None

    def load(self) -> Callable[[Any], Any]:
        """The backend function.

        Raises
        ------
        InputError
            If its optional package is not installed (naming how to install it).
        """
        if not self.available():
            raise InputError(f"the {self.name!r} backend needs the {self.requires} package: "
                             f"{self.install}")
        module, name = self.function.split(":")
        return getattr(importlib.import_module(module), name)


BACKENDS: dict[str, Backend] = {b.name: b for b in (
    Backend("qhull", "voroskel.skeleton.voronoi:delaunay_qhull", None, "part of scipy", exact=False,
            summary="scipy.spatial.Delaunay (Qhull), always installed; it merges nearly "
            "degenerate facets, so every chosen pole is re-checked to be locally Delaunay",
            imports=("scipy.spatial",),
            # the bunny after two Loop rounds (557,042 vertices): 1.57 GB (paper), 1.50 GB
            # and 1.53 GB in the Delaunay worker (robust)
            bytes_per_vertex={"paper": 2_820, "robust": 5_440}),
    Backend("tetgen", "voroskel.skeleton.voronoi:delaunay_tetgen", "tetgenpy",
            "pip install '.[fast]' in the voroskel checkout", exact=True,
            summary="TetGen's exact predicates through tetgenpy (AGPL-3.0); the same "
            "tetrahedra as Qhull on general input, 3-7x faster on the Delaunay step",
            imports=("tetgenpy",),
            # the same: 0.85 GB (paper), 0.97 GB and 0.58 GB in the worker (robust)
            bytes_per_vertex={"paper": 1_520, "robust": 2_790}),
)}


#: Resident bytes of a run before its arrays (Python, numpy, scipy, the backend): what
#: a run on a tiny mesh peaks at, measured (0.1-0.15 GB), rounded up.
BASE_BYTES = 200 * 2**20

#: The name that picks the fastest exact backend installed, and the order it tries.
AUTO = "auto"
#: Preference of ``auto``: fastest first (TetGen: 3-7x Qhull on the Delaunay step, and
#: exact); the last one is always installed.
AUTO_ORDER = ("tetgen", "qhull")

#: Every value ``--backend`` accepts.
BACKEND_CHOICES = (AUTO, *BACKENDS)


def resolve_backend(name: str) -> str:
    """The registered backend ``name`` stands for: itself, or for ``auto`` the first of
    :data:`AUTO_ORDER` that is installed.

    Raises
    ------
    InputError
        If ``name`` is neither ``auto`` nor registered.
    """
    if name == AUTO:
        return next(b for b in AUTO_ORDER if BACKENDS[b].available())
    return get_backend(name).name


def get_backend(name: str) -> Backend:
    """The registered backend called ``name`` (``auto``: the one it resolves to).

    Raises
    ------
    InputError
        If there is none, listing the registered names.
    """
    if name == AUTO:
        return BACKENDS[resolve_backend(name)]
    try:
        return BACKENDS[name]
    except KeyError:
        raise InputError(f"unknown Delaunay backend {name!r}; registered: "
                         f"{', '.join(BACKEND_CHOICES)}") from None


def available_backends() -> list[str]:
    """Names of the registered backends whose packages are installed, in registry order."""
    return [name for name, b in BACKENDS.items() if b.available()]
