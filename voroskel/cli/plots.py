"""``voroskel plot``: the histograms behind a result's thresholds, as PNG files.

From a folder written by ``voroskel extract`` it draws, for the inner and the outer
skeleton:

* ``cos_phi_histograms.png``: the histogram of cos phi over the interior skeletal
  edges, with the strong and weak thresholds of the hysteresis marked (the paper's
  Figs. 12 and 16), linear and logarithmic counts;
* ``distance_histograms.png``: the histogram of the skeletal-vertex-to-surface
  distances with the distance filter's T_dist marked (Fig. 18's filter).

matplotlib renders off screen (Agg); nothing here needs a display.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from voroskel.mesh import properties as prop
from voroskel.mesh.properties import SIDES

PLOT_FILES = ("cos_phi_histograms.png", "distance_histograms.png")


def write_plots(outdir: str | Path, dest: str | Path | None = None) -> list[Path]:
    """Write the two histogram figures of a result folder.

    Parameters
    ----------
    outdir : path-like
        A folder written by :func:`voroskel.write_outputs`.
    dest : path-like, optional
        Where the PNGs go (default: ``outdir``).

    Returns
    -------
    list of Path

    Raises
    ------
    InputError
        If ``outdir`` is not a complete result folder.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from voroskel.mesh.write import atomic_write
    from voroskel.output import read_outputs

    res = read_outputs(outdir)
    summary = res["summary"]
    target = Path(dest) if dest is not None else Path(outdir)
    target.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    for row, side in zip(axes, SIDES, strict=True):
        cos = np.asarray(res[side][prop.E_COS_PHI], dtype=np.float64)
        t = summary[side]["thresholds"]
        for ax, log in zip(row, (False, True), strict=True):
            ax.hist(cos, bins=100, range=(-1, 1), color="0.45", log=log)
            for key, pct, style in (("T_strong", "strong_percentile", "-"),
                                    ("T_weak", "weak_percentile", "--")):
                if t.get(key) is not None:
                    ax.axvline(t[key], color="tab:red", ls=style, lw=1.2,
                               label=f"{key} = {t[key]:.3f} ({t[pct]:g} %)")
            ax.set_xlabel("cos φ of adjacent skeletal triangles")
            ax.set_ylabel("edges" + (" (log)" if log else ""))
            ax.set_title(f"{side} skeleton, {len(cos):,} edges")
            ax.legend(fontsize=7, loc="upper left")
    paths.append(_save(fig, target / PLOT_FILES[0], atomic_write))
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, side in zip(axes, SIDES, strict=True):
        d = np.asarray(res[side][prop.V_DISTANCE], dtype=np.float64)
        d = d[np.isfinite(d)]
        t = summary[side]["thresholds"]
        if len(d):
            ax.hist(d, bins=100, range=(0, float(np.percentile(d, 99.5))), color="0.45")
        if t.get("T_dist") is not None:
            ax.axvline(t["T_dist"], color="tab:blue", lw=1.2,
                       label=f"T_dist = {t['T_dist']:.4g} ({t['distance_percentile']:g} %)")
            ax.legend(fontsize=7)
        ax.set_xlabel("distance of the skeletal vertex to its surface vertex")
        ax.set_ylabel("vertices")
        ax.set_title(f"{side} skeleton, {len(d):,} vertices")
    paths.append(_save(fig, target / PLOT_FILES[1], atomic_write))
    plt.close(fig)
    return paths


def _save(fig: Any, path: Path, atomic_write: Any) -> Path:
    fig.tight_layout()
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=110)
    return path


def run_plot_command(args: argparse.Namespace) -> int:
    """Body of ``voroskel plot``."""
    for p in write_plots(args.outdir, args.dest):
        print(f"wrote {p}")
    return 0


def register(sub: Any) -> None:
    """Add the ``plot`` command to the ``voroskel`` command line."""
    p = sub.add_parser(
        "plot", help="draw a result's cos phi and distance histograms with its thresholds",
        description="Write cos_phi_histograms.png (the paper's Figs. 12 and 16: cos phi of "
        "the skeletal edges with the strong and weak thresholds) and "
        "distance_histograms.png (the distances with T_dist) for a folder written by "
        "voroskel extract.")
    p.add_argument("outdir", metavar="OUTDIR", help="a folder written by voroskel extract")
    p.add_argument("--dest", metavar="DIR", default=None,
                   help="where to write the PNGs (default: OUTDIR)")
    p.add_argument("--debug", action="store_true",
                   help="show the traceback of unexpected errors")
    p.set_defaults(func=run_plot_command)
