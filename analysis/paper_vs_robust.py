"""Paper vs robust, side by side: a noisy CAD part, a noisy smooth shape and a scan.

    python -m analysis.paper_vs_robust --data ../shared/data/meshes --out analysis/results

Writes ``paper_vs_robust.png`` (one row per mesh: the paper's recipe on the left, the
robust default on the right, ridges white and ravines black) and
``paper_vs_robust.json`` (the counts and curve quality of every panel). The meshes:
fandisk with Gaussian noise of 0.25 % of its bounding-box diagonal, the lens with
0.5 %, and the Stanford bunny of the paper's Fig. 19 as it is.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

import voroskel
from analysis.metrics import curve_quality
from analysis.truth import lens_case
from paper_figures import common as c
from voroskel.io import read_mesh_arrays

IMAGE = "paper_vs_robust.png"


def cases(data: Path) -> list[tuple[str, Any, c.View]]:
    """(title, mesh, view) of each row."""
    def noisy(V: np.ndarray, F: np.ndarray, pct: float) -> tuple[np.ndarray, np.ndarray]:
        diag = float(np.linalg.norm(np.ptp(V, axis=0)))
        rng = np.random.default_rng(7)
        return V + rng.normal(size=V.shape) * (pct / 100 * diag), F

    V, F = read_mesh_arrays(data / "fandisk.obj")
    Vl, Fl, _ = lens_case()
    return [
        ("fandisk, noise 0.25 %", noisy(V, F, 0.25), ((0.6, -0.5, 1.0), (0.0, 1.0, 0.0))),
        ("lens, noise 0.5 %", noisy(Vl, Fl, 0.5), ((0.4, -1.0, 0.7), (0.0, 0.0, 1.0))),
        ("Stanford bunny (Fig. 19)", data / "bunny_hoppe_closed.off",
         ((-0.45, 0.25, 1.0), (0.0, 1.0, 0.0))),
    ]


def make(data: Path, out: Path, log: Any = print) -> dict[str, Any]:
    """Run both presets on every case, render the panels, write the PNG and JSON."""
    rows, titles, numbers = [], [], {}
    for title, mesh, view in cases(data):
        row = []
        for preset in ("paper", "robust"):
            r = voroskel.extract(mesh, voroskel.Params.preset(preset))
            row.append(c.render_features(r, view, size=(520, 520), width=2.5))
            mask = r.array("e:ridge") | r.array("e:ravine")
            q = curve_quality(r.edges, mask, len(r.vertices))
            s = r.summary()["features"]
            numbers[f"{title}, {preset}"] = {
                "ridge_edges": s["ridge_edges"], "ravine_edges": s["ravine_edges"],
                "polylines": q["polylines"],
                "median_polyline_edges": q["median_polyline_edges"],
                "single_edge_share": q["single_edge_share"],
                "seconds": round(sum(r.timings.values()), 2)}
            log(f"{title}, {preset}: {numbers[f'{title}, {preset}']}")
        rows.append(row)
        titles.append([f"{title}: paper", f"{title}: robust"])
    out.mkdir(parents=True, exist_ok=True)
    c.save_png(c.compose(rows, titles), out / IMAGE)
    rec = {"image": IMAGE, "numbers": numbers,
           "caption": "Ridges (white) and ravines (black): the paper's recipe (left) and "
                      "the robust default (right), each with its fixed parameters."}
    (out / "paper_vs_robust.json").write_text(json.dumps(c.clean(rec), indent=1) + "\n")
    return rec


def main(argv: list[str] | None = None) -> int:
    """Command line."""
    p = argparse.ArgumentParser(prog="python -m analysis.paper_vs_robust",
                                description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default=os.environ.get("VOROSKEL_DATA"),
                   help="folder of the real meshes (default: $VOROSKEL_DATA)")
    p.add_argument("--out", default="analysis/results", help="output folder")
    a = p.parse_args(argv)
    if not a.data or not Path(a.data).is_dir():
        print("analysis.paper_vs_robust: error: give --data DIR (the meshes)", file=sys.stderr)
        return 2
    make(Path(a.data), Path(a.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
