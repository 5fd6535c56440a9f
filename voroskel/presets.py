"""Named parameter sets: the paper's recipe and the robust default, one registry.

A preset is a set of :class:`voroskel.params.Params` fields; ``--preset NAME`` (or
:meth:`Params.preset`) starts from it, and any other option changes it further.

* ``paper``: exactly the method of Yoshizawa, Belyaev and Seidel (2002), the
  reference the figures of ``paper_figures/`` reproduce: ridges and ravines are the
  sharp edges of the smoothed inner and outer skeletal meshes (hysteresis on
  percentiles of cos phi, distance filter).
* ``robust``: the same skeletons, but the ridges and ravines come from
  :mod:`voroskel.robust`: a noise level estimated from the mesh, sharp creases by
  normal voting and a wedge fit, smooth crests by noise-adapted curvature fits, clean
  one-edge-wide curves. It holds up under noise and on CAD parts where the paper's
  fixed percentile quota does not (``analysis/results/comparison.md``).

Adding a preset is one entry here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from voroskel.errors import InputError


@dataclass(frozen=True)
class Preset:
    """A named set of parameter values.

    Attributes
    ----------
    name : str
    summary : str
        One sentence for ``--help`` and the docs.
    values : dict
        ``Params`` field name to value.
    """

    name: str
    summary: str
    values: dict[str, Any] = field(default_factory=dict)


PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("robust", "noise-adaptive creases and crests with clean curves (the default)",
           {"method": "robust"}),
    Preset("paper", "the paper's recipe: sharp skeletal edges by cos phi percentiles, "
           "hysteresis and the distance filter, as in Figs. 13-18", {"method": "paper"}),
)}

#: The preset :class:`voroskel.params.Params` defaults to.
DEFAULT_PRESET = "robust"


def get_preset(name: str) -> Preset:
    """The registered preset ``name``.

    Raises
    ------
    InputError
        If there is none, listing the registered names.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(f"unknown preset {name!r}; registered: {', '.join(PRESETS)}") from None
