"""The scans' curve-quality page of analysis.paper_vs_robust: its verdicts."""

from __future__ import annotations

from analysis.paper_vs_robust import scan_table


def _row(mesh: str, method: str, median: float, single: float) -> dict:
    q = {"edges": 100, "polylines": 10, "median_polyline_edges": median,
         "single_edge_share": single, "branching_share": 0.0}
    return {"mesh": mesh, "method": method, "all": q}


def test_verdicts_follow_the_targets() -> None:
    page = scan_table([_row("a.off", "paper", 3, 0.30), _row("a.off", "robust", 12, 0.05),
                       _row("b.off", "paper", 3, 0.30), _row("b.off", "robust", 11, 0.12)])
    a = next(ln for ln in page.splitlines() if ln.startswith("- a.off"))
    b = next(ln for ln in page.splitlines() if ln.startswith("- b.off"))
    assert a.count("met") == 2 and "missed" not in a  # 5 % single edges, 4.0x longer
    assert "12.0 %" not in b and b.count("**missed**") == 2  # 12 % and 3.7x
    assert "3.7x" in b and "4.0x" in a
    assert "| a.off | robust | 100 | 10 | 12 | 5.0% | 0.0% |" in page
