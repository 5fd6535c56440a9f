"""Paper vs robust, side by side: a noisy CAD part, a noisy smooth shape and a scan.

    python -m analysis.paper_vs_robust --data ../shared/data/meshes --out analysis/results

Writes ``paper_vs_robust.png`` (one row per mesh: the paper's recipe on the left, the
robust default on the right, ridges white and ravines black) and
``paper_vs_robust.json`` (the counts and curve quality of every panel). The meshes:
fandisk with Gaussian noise of 0.25 % of its bounding-box diagonal, the lens with
0.5 %, and the Stanford bunny of the paper's Fig. 19 as it is.

It also writes ``paper_vs_robust.md``: the curve quality of both methods on the scans
(:data:`SCANS`: polylines, median polyline length in edges, share of single-edge
polylines, share of feature vertices with more than two feature neighbours), against
the targets of the robust method (single-edge share at most 10 %, median length at
least four times the paper recipe's).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import voroskel
from paper_figures import common as c
from voroskel.datasets.metrics import curve_quality
from voroskel.datasets.truth import lens_case
from voroskel.lines.polyline import line_quality
from voroskel.mesh import read_mesh_arrays
from voroskel.mesh.orientation import bbox_diagonal

IMAGE = "paper_vs_robust.png"
#: The scans of the curve-quality table (the paper's bunny and mannequin, the Igea head).
SCANS = ("bunny_hoppe_closed.off", "igea.ply", "mannequin_hoppe_open.off")


def cases(data: Path) -> list[tuple[str, Any, c.View]]:
    """(title, mesh, view) of each row."""
    def noisy(V: np.ndarray, F: np.ndarray, pct: float) -> tuple[np.ndarray, np.ndarray]:
        diag = bbox_diagonal(V)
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
            t0 = time.perf_counter()
            r = voroskel.extract(mesh, voroskel.Params.preset(preset))
            wall = time.perf_counter() - t0
            # each method's drawn lines: the paper's edges, the robust curves (0.5)
            render = c.render_curves if preset == "robust" else c.render_features
            row.append(render(r, view, size=(520, 520), width=2.5))
            mask = r.array("e:ridge") | r.array("e:ravine")
            q = curve_quality(r.edges, mask, len(r.vertices))
            s = r.summary()["features"]
            numbers[f"{title}, {preset}"] = {
                "ridge_edges": s["ridge_edges"], "ravine_edges": s["ravine_edges"],
                "polylines": q["polylines"],
                "median_polyline_edges": q["median_polyline_edges"],
                "single_edge_share": q["single_edge_share"],
                "seconds": round(wall, 2)}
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


def scan_quality(data: Path, log: Any = print) -> list[dict[str, Any]]:
    """Curve quality of both methods on every scan of :data:`SCANS` found in ``data``."""
    rows = []
    for name in SCANS:
        if not (data / name).is_file():
            continue
        for preset in ("paper", "robust"):
            r = voroskel.extract(data / name, voroskel.Params.preset(preset))
            row: dict[str, Any] = {"mesh": name, "method": preset,
                                   "vertices": len(r.vertices)}
            for kind, key in (("ridges", "e:ridge"), ("ravines", "e:ravine"),
                              ("all", None)):
                mask = (r.array("e:ridge") | r.array("e:ravine")) if key is None \
                    else r.array(key)
                row[kind] = {"edges": int(mask.sum()),
                             **curve_quality(r.edges, mask, len(r.vertices))}
            # the curves a user draws (0.5: sub-edge lines on the input for robust), in
            # lengths of the mean edge of the surface they lie on
            LV, LF = np.asarray(r.line_vertices), np.asarray(r.line_faces)
            h = float(np.linalg.norm(LV[LF[:, [1, 2, 0]]] - LV[LF], axis=2).mean())
            row["curves"] = line_quality([*r.ridge_lines, *r.ravine_lines], h)
            rows.append(row)
            log(f"{name}, {preset}: {row['all']}")
    return rows


def scan_table(rows: list[dict[str, Any]]) -> str:
    """The Markdown page of :func:`scan_quality`, with each target's verdict."""
    out = ["# Curve quality on scans: the paper's recipe and the robust method", "",
           "Regenerate with `python -m analysis.paper_vs_robust --data "
           "../shared/data/meshes --out analysis/results`. Ridges and ravines together "
           "(per type in `paper_vs_robust.json`); each method with its fixed defaults.",
           "", "| mesh | method | feature edges | polylines | median edges | single-edge "
           "share | branching share |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        q = r["all"]
        out.append(f"| {r['mesh']} | {r['method']} | {q['edges']:,} | {q['polylines']:,} | "
                   f"{q['median_polyline_edges']:.0f} | {q['single_edge_share']:.1%} | "
                   f"{q['branching_share']:.1%} |")
    out += ["", "The curves (`ridge_lines`, `ravine_lines`: for the robust method the "
            "sub-edge lines on the input surface), lengths in mean edge lengths h of the "
            "surface they lie on; targets (issue 24): median length at least 12 h, "
            "single-segment share at most 2 %, branching share at most 1 %.", "",
            "| mesh | method | polylines | median length (h) | single-segment share | "
            "branching share | targets |", "|---|---|---|---|---|---|---|"]
    for r in (r for r in rows if "curves" in r):  # rows of 0.4 have none
        q = r["curves"]
        ok = (q["median_length_h"] >= 12 and q["single_segment_share"] <= 0.02
              and q["branching_share"] <= 0.01)
        out.append(f"| {r['mesh']} | {r['method']} | {q['polylines']:,} | "
                   f"{q['median_length_h']:.1f} | {q['single_segment_share']:.1%} | "
                   f"{q['branching_share']:.1%} | {'met' if ok else 'missed'} |")
    out += ["", "Targets of the robust method:", ""]
    by = {(r["mesh"], r["method"]): r["all"] for r in rows}
    for name in dict.fromkeys(r["mesh"] for r in rows):
        p, q = by.get((name, "paper")), by.get((name, "robust"))
        if p is None or q is None:
            continue
        single_ok = q["single_edge_share"] <= 0.10
        ratio = q["median_polyline_edges"] / max(p["median_polyline_edges"], 1e-9)
        out.append(f"- {name}: single-edge share {q['single_edge_share']:.1%} (target ≤ "
                   f"10 %: {'met' if single_ok else '**missed**'}); median length "
                   f"{q['median_polyline_edges']:.0f} against {p['median_polyline_edges']:.0f}"
                   f" edges, {ratio:.1f}x (target ≥ 4x: "
                   f"{'met' if ratio >= 4 else '**missed**'})")
    return "\n".join(out) + "\n"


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
    rows = scan_quality(Path(a.data))
    (Path(a.out) / "paper_vs_robust_scans.json").write_text(json.dumps(rows, indent=1) + "\n")
    (Path(a.out) / "paper_vs_robust.md").write_text(scan_table(rows), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
