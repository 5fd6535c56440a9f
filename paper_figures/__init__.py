"""Regenerate every figure of Yoshizawa, Belyaev, Seidel (PG 2002) from real data.

``python -m paper_figures --data DIR`` runs one script per figure (the modules listed
in :data:`FIGURES`, each with ``make(ctx) -> dict``), writes the PNGs and a JSON of
numbers per figure to ``paper_figures/images/`` and the gallery page
``paper_figures/README.md``. See :mod:`paper_figures.common` for the shared machinery.
"""

from __future__ import annotations

#: The figure scripts in the paper's order (Fig. 7, the rejected Crust
#: reconstruction, has none: see :data:`SKIPPED`).
FIGURES: tuple[str, ...] = (
    "fig01_overview",
    "fig04_voronoi_2d",
    "fig05_ellipsoid_poles",
    "fig06_head_poles",
    "fig08_pole_edges",
    "fig09_skeleton",
    "fig10_density",
    "fig11_normals",
    "fig12_histogram",
    "fig13_sharp_edges",
    "fig14_hysteresis",
    "fig15_smoothed",
    "fig16_histogram_smoothed",
    "fig17_hysteresis_smoothed",
    "fig18_ridges_mannequin",
    "fig19_bunny_head",
)

#: Figures of the paper deliberately not regenerated, with the reason.
SKIPPED: dict[int, str] = {
    7: "Fig. 7 skipped: Crust reconstruction of the inner skeleton, which the paper "
       "shows only to reject it (holes near non-manifold skeleton points); voroskel "
       "does not implement the Crust algorithm and uses the paper's two-sided "
       "skeletal surface instead (Figs. 8-9).",
}
