"""``python -m paper_figures --data DIR [--out DIR] [--only fig12 ...]``: remake the figures.

Runs every figure script (or those named with ``--only``), prints progress, writes
each PNG with its JSON record into ``--out`` and regenerates the gallery page from
all the records found there.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from paper_figures import FIGURES
from paper_figures.common import Context, write_record
from paper_figures.gallery import load_records, write_gallery

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "images"


def select(only: Sequence[str] | None) -> list[str]:
    """Module names of the figures to make; ``only`` matches ids (``fig12``) or names."""
    if not only:
        return list(FIGURES)
    picked = [m for m in FIGURES if any(m == o or m.split("_")[0] == o for o in only)]
    unknown = [o for o in only if not any(m == o or m.split("_")[0] == o for m in FIGURES)]
    if unknown:
        raise SystemExit(f"unknown figure(s): {', '.join(unknown)}; have: "
                         + ", ".join(m.split("_")[0] for m in FIGURES))
    return picked


def run(ctx: Context, modules: Sequence[str], gallery: Path | None) -> list[dict[str, Any]]:
    """Make the figures of ``modules`` with ``ctx``; write their records and the gallery.

    Returns
    -------
    list of dict
        The records made in this run.
    """
    made = []
    t_all = time.perf_counter()
    for k, name in enumerate(modules, 1):
        mod = importlib.import_module(f"paper_figures.{name}")
        ctx.progress(f"[{k}/{len(modules)}] {name} ...")
        t0 = time.perf_counter()
        rec = mod.make(ctx)
        write_record(ctx, rec)
        size = (ctx.out / rec["image"]).stat().st_size
        ctx.progress(f"    wrote {rec['image']} ({size / 1024:.0f} KB) in "
                     f"{time.perf_counter() - t0:.1f} s")
        made.append(rec)
    if gallery is not None:
        write_gallery(load_records(ctx.out), gallery, ctx.out)
        ctx.progress(f"gallery: {gallery}")
    ctx.progress(f"done: {len(made)} figures in {time.perf_counter() - t_all:.1f} s")
    return made


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(prog="python -m paper_figures", description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, type=Path,
                    help="folder with the real meshes (mannequin_hoppe_open.off, "
                         "venus-original.off, bunny_hoppe_closed.off)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT,
                    help=f"folder for the PNGs and JSON records (default {DEFAULT_OUT})")
    ap.add_argument("--gallery", type=Path, default=None,
                    help="gallery page to write (default paper_figures/README.md for the "
                         "default --out, else OUT/README.md)")
    ap.add_argument("--no-gallery", action="store_true", help="do not write the gallery")
    ap.add_argument("--only", nargs="+", metavar="FIG",
                    help="make only these figures (ids like fig12 or module names)")
    args = ap.parse_args(argv)
    modules = select(args.only)
    try:
        ctx = Context.from_data(args.data, args.out, progress=lambda s: print(s, flush=True))
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    gallery = None
    if not args.no_gallery:
        gallery = args.gallery or (HERE / "README.md" if args.out.resolve() == DEFAULT_OUT
                                   else args.out / "README.md")
    run(ctx, modules, gallery)
    return 0


if __name__ == "__main__":
    sys.exit(main())
