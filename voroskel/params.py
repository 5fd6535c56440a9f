"""Every threshold of the method, with the paper's default and where it comes from.

The paper is Yoshizawa, Belyaev, Seidel, "A 3D Voronoi-based Skeleton and Associated
Surface Features", Pacific Graphics 2002. Section and figure numbers below refer to it.
Where the paper gives no number (the smoothing step size and iteration count, the
numerical safeguards) the default is ours and the help text says so.

The command line is generated from this file: each field becomes one ``--option``
whose help is the field's ``help`` metadata (:meth:`Params.add_arguments`,
:meth:`Params.from_namespace`), so the two can never drift apart. This module imports
no geometry library, so building the command line stays fast.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass, field
from typing import Any

from voroskel.backends import AUTO_ORDER, BACKEND_CHOICES, BACKENDS, get_backend
from voroskel.errors import InputError


def _f(default: Any, help: str, section: str, **kw: Any) -> Any:
    return field(default=default, metadata={"help": help, "section": section, **kw})


@dataclass(frozen=True)
class Params:
    """Parameters of the whole pipeline, defaults from the paper.

    Percentiles are given in percent (``3.0`` means 3 %). ``None`` for a percentile
    means "the paper's choice for the current smoothing setting" and is resolved by
    :meth:`resolved_percentiles`; the value actually used is reported in the summary.
    """

    # --- Section 4: how ridges and ravines are found --------------------------------
    method: str = _f(
        "robust",
        "How ridges and ravines are found: 'robust' (ours: a noise level estimated "
        "from the mesh, sharp creases by normal voting and a wedge fit, smooth crests by "
        "noise-adapted curvature fits, clean one-edge curves; the skeletons are computed "
        "as in the paper) or 'paper' (the paper's sharp skeletal edges, Figs. 13-18). "
        "--preset paper gives the paper's whole recipe.",
        "4",
        choices=("robust", "paper"),
    )
    # --- Section 3: sampling density -------------------------------------------------
    subdivide: int | None = _f(
        None,
        "Loop subdivision rounds. Default: as many as needed to reach --min-vertices "
        "(the paper subdivides the 689-vertex mannequin twice, to 10,883 vertices, "
        "Fig. 10); 0 turns subdivision off.",
        "3, Fig. 10",
    )
    min_vertices: int = _f(
        10_000,
        "With automatic subdivision, subdivide a mesh with fewer vertices than this "
        "until it has at least this many (the poles approximate the skeleton only "
        "for dense sampling). 10,000 is ours; the paper's mannequin reaches 10,883.",
        "3, Fig. 10",
    )
    # --- Section 2: Voronoi poles ------------------------------------------------------
    backend: str = _f(
        "auto",
        "Delaunay tetrahedralization backend (not in the paper): 'auto' (the default): "
        "the fastest exact one installed, in the order "
        + ", ".join(AUTO_ORDER) + "; "
        + "; ".join(f"'{b.name}': {b.summary}" for b in BACKENDS.values())
        + ". All give the same tetrahedra on general input.",
        "2",
        choices=BACKEND_CHOICES,
    )
    degenerate_tolerance: float = _f(
        1e-10,
        "Tetrahedra whose volume relative to the product of the three edge lengths at a "
        "corner is below this have no reliable circumcenter and are ignored when "
        "choosing poles (a numerical safeguard, not in the paper).",
        "2",
    )
    # --- Section 4: Laplacian smoothing flow ---------------------------------------------
    smooth_iterations: int = _f(
        10,
        "Iterations of the Laplacian smoothing flow on the skeletal meshes (Fig. 15); "
        "0 turns smoothing off. The paper gives no count; 10 is ours.",
        "4, Fig. 15",
    )
    smooth_step: float = _f(
        0.5,
        "Step size (the 'positive scale factor') of the Laplacian smoothing flow, "
        "in (0, 1]. The paper gives no value; 0.5 is ours.",
        "4, Fig. 15",
    )
    smooth_weights: str = _f(
        "uniform",
        "Laplacian weights: 'uniform' (the paper's average of the neighbours) or "
        "'cotangent' (libigl's cotmatrix, normalised per vertex).",
        "4",
        choices=("uniform", "cotangent"),
    )
    # --- Section 4: sharp skeletal edges, hysteresis -----------------------------------
    strong_percentile: float | None = _f(
        None,
        "Strong sharp edges: cos(phi) below this percentile of all interior skeletal "
        "edges. Default 3 without smoothing (paper, Fig. 13), 1 with it (Fig. 17).",
        "4, Fig. 13/17",
    )
    weak_percentile: float | None = _f(
        None,
        "Weak sharp edges, kept when their chain holds a strong edge (hysteresis). "
        "Default 5 without smoothing (paper, Fig. 14), 3 with it (Fig. 17).",
        "4, Fig. 14/17",
    )
    # --- Section 4: distance filter ----------------------------------------------------
    distance_filter: bool = _f(
        True,
        "Keep only sharp edges whose skeletal vertices are close to their surface "
        "vertices (paper, Fig. 18, right); --no-distance-filter turns it off.",
        "4, Fig. 18",
    )
    inner_distance_percentile: float = _f(
        40.0,
        "T_dist for the inner skeleton: percentile of the skeletal vertex to surface "
        "vertex distances (paper: 40).",
        "4, Fig. 18",
    )
    outer_distance_percentile: float = _f(
        50.0,
        "T_dist for the outer skeleton (paper: 50).",
        "4, Fig. 18",
    )

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`~voroskel.errors.InputError` naming the first bad value."""
        if self.subdivide is not None and not 0 <= self.subdivide <= 8:
            raise InputError(f"subdivide must be between 0 and 8, got {self.subdivide}")
        if self.min_vertices < 0:
            raise InputError(f"min_vertices must be >= 0, got {self.min_vertices}")
        get_backend(self.backend)
        if self.method not in _choices("method"):
            raise InputError(f"method must be 'robust' or 'paper', got {self.method!r}")
        if self.smooth_weights not in _choices("smooth_weights"):
            raise InputError(
                f"smooth_weights must be 'uniform' or 'cotangent', got {self.smooth_weights!r}"
            )
        if self.smooth_iterations < 0:
            raise InputError(f"smooth_iterations must be >= 0, got {self.smooth_iterations}")
        if not 0.0 < self.smooth_step <= 1.0:
            raise InputError(f"smooth_step must be in (0, 1], got {self.smooth_step}")
        if not self.degenerate_tolerance >= 0.0:
            raise InputError("degenerate_tolerance must be >= 0")
        for name in ("inner_distance_percentile", "outer_distance_percentile"):
            v = getattr(self, name)
            if not 0.0 <= v <= 100.0:
                raise InputError(f"{name} must be in [0, 100], got {v}")
        strong, weak = self.resolved_percentiles()
        if not 0.0 <= strong <= 100.0 or not 0.0 <= weak <= 100.0:
            raise InputError("sharpness percentiles must be in [0, 100]")
        if weak < strong:
            raise InputError(
                f"weak_percentile ({weak}) must be >= strong_percentile ({strong}): "
                "weak edges include the strong ones"
            )

    @property
    def smoothing(self) -> bool:
        """True when the Laplacian smoothing flow runs."""
        return self.smooth_iterations > 0

    def resolved_percentiles(self) -> tuple[float, float]:
        """The (strong, weak) percentiles in use: the paper's pair for the smoothing setting.

        Returns
        -------
        tuple of float
            (3, 5) without smoothing, (1, 3) with it, unless set explicitly.
        """
        strong_default, weak_default = (1.0, 3.0) if self.smoothing else (3.0, 5.0)
        strong = strong_default if self.strong_percentile is None else self.strong_percentile
        weak = weak_default if self.weak_percentile is None else self.weak_percentile
        return float(strong), float(weak)

    def distance_percentile(self, side: str) -> float:
        """T_dist's percentile for the ``'inner'`` or ``'outer'`` skeleton."""
        if side not in ("inner", "outer"):
            raise InputError(f"side must be 'inner' or 'outer', got {side!r}")
        return getattr(self, f"{side}_distance_percentile")

    def replace(self, **changes: Any) -> Params:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All fields, plus the resolved percentiles, as plain JSON-able values."""
        d = dataclasses.asdict(self)
        d["strong_percentile_used"], d["weak_percentile_used"] = self.resolved_percentiles()
        return d

    @classmethod
    def preset(cls, name: str, **changes: Any) -> Params:
        """The parameters of a named preset (:data:`voroskel.presets.PRESETS`), changed.

        Raises
        ------
        InputError
            If the preset is unknown or a change is invalid.
        """
        from voroskel.presets import get_preset

        return cls(**{**get_preset(name).values, **changes})

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Add one ``--option`` per field to ``parser``, with the field's help and section.

        Options left out on the command line are absent from the parsed namespace
        (``argparse.SUPPRESS``), so :meth:`from_namespace` keeps the field's default.
        """
        from voroskel.presets import DEFAULT_PRESET, PRESETS

        group = parser.add_argument_group(
            "method parameters (defaults from the paper; section numbers in brackets)"
        )
        group.add_argument(
            "--preset", choices=tuple(PRESETS), default=argparse.SUPPRESS,
            help="start from a named parameter set, then apply the options below: "
            + "; ".join(f"'{p.name}': {p.summary}" for p in PRESETS.values())
            + f" (default: {DEFAULT_PRESET})")
        for f in dataclasses.fields(cls):
            meta = f.metadata
            kw: dict[str, Any] = {"dest": f.name, "default": argparse.SUPPRESS,
                                  "help": f"{meta['help']} [sec. {meta['section']}]"}
            if f.type in ("bool", bool):
                kw["action"] = argparse.BooleanOptionalAction
            else:
                type_name = str(f.type).split("|")[0].strip()
                kw["type"] = {"int": int, "float": float, "str": str}.get(type_name, str)
                if "choices" in meta:
                    kw["choices"] = meta["choices"]
                else:
                    kw["metavar"] = type_name.upper()
                kw["help"] += f" (default: {'auto' if f.default is None else f.default})"
            group.add_argument("--" + f.name.replace("_", "-"), **kw)

    @classmethod
    def from_namespace(cls, ns: argparse.Namespace) -> Params:
        """The parameters given on a command line built with :meth:`add_arguments`."""
        given = {k: getattr(ns, k) for k in PARAM_FIELDS if hasattr(ns, k)}
        return cls.preset(ns.preset, **given) if hasattr(ns, "preset") else cls(**given)


def _choices(name: str) -> tuple[str, ...]:
    return PARAM_FIELDS[name].metadata["choices"]


PARAM_FIELDS: dict[str, dataclasses.Field] = {f.name: f for f in dataclasses.fields(Params)}
