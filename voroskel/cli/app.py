"""The ``voroskel`` command: ``extract`` a mesh's skeleton and features, or run a ``demo``.

Every field of :class:`voroskel.params.Params` is an option of ``extract`` and
``demo``, with the paper's default and the help text written beside the field.
Errors caused by the input print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voroskel._version import __version__
from voroskel.cli.options import add_common_options, add_output_options
from voroskel.errors import VoroskelError, counted
from voroskel.params import Params

EXIT_INPUT = 2
#: Further subcommands, each a module with ``register(subparsers)`` adding a parser whose
#: defaults hold ``func(args) -> exit status``. A module that fails to import is a bug
#: and must fail loudly, never make its command vanish.
SUBCOMMAND_MODULES = ("voroskel.cli.batch", "voroskel.cli.viewer", "voroskel.cli.plots")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``voroskel`` command."""
    parser = argparse.ArgumentParser(
        prog="voroskel",
        description="Voronoi-based skeleton, ridges and ravines of triangle meshes "
        "(Yoshizawa, Belyaev, Seidel, Pacific Graphics 2002).",
    )
    parser.add_argument("--version", action="version", version=f"voroskel {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ex = sub.add_parser(
        "extract", help="skeletal meshes, ridges and ravines of one mesh",
        description="Run the whole method on MESH and write the inner and outer skeletal "
        "meshes, the surface with ridge/ravine edge labels, the polylines and a JSON summary "
        "to OUTDIR.",
    )
    ex.add_argument("mesh", metavar="MESH",
                    help="triangle mesh (.obj, .off, .ply, .stl; .gltf, .glb, .3mf with the "
                    "'scenes' extra)")
    ex.add_argument("-o", "--output", metavar="OUTDIR", required=True,
                    help="output folder (created if missing)")
    ex.add_argument("--use-normals", action="store_true",
                    help="point clouds: orient the normals by the normals stored in the "
                    "file. Ignored unless given: stored normals are often unreliable (flipped, "
                    "or made from the mesh a cloud was sampled from, which gives its creases "
                    "away), so by default the orientation comes from the points alone")
    ex.add_argument("--reconstruct", action="store_true",
                    help="point clouds: also reconstruct a surface on the points (Cocone) "
                    "and run the mesh pipeline on it, writing surface.ply and the paper's "
                    "skeletal meshes of the cloud (default: off; the labels stay the "
                    "points' own, except with --preset paper, which always reconstructs; "
                    "the same as --cloud-reconstruct)")
    add_output_options(ex)
    add_common_options(ex)

    demo = sub.add_parser(
        "demo", help="run the whole pipeline on a built-in analytic shape",
        description="Run the method on a built-in three-lobed blob (no data needed) and "
        "write its outputs.",
    )
    demo.add_argument("-o", "--output", metavar="OUTDIR", default=None,
                      help="output folder (default: ./voroskel-demo)")
    add_output_options(demo)
    add_common_options(demo)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _run(args: argparse.Namespace, mesh: Any, out: Path) -> int:
    if isinstance(mesh, (str, Path)):
        from voroskel.cloud import is_point_cloud_file

        if is_point_cloud_file(mesh):
            return _run_cloud(args, Path(mesh), out)
    from voroskel.output import check_output_dir, meshes_beside, write_outputs
    from voroskel.pipeline import extract

    params = Params.from_namespace(args)
    if getattr(args, "use_normals", False) and not args.quiet:
        print("voroskel: warning: --use-normals applies to point clouds only; ignored for "
              "a mesh", file=sys.stderr)
    inputs = (mesh,) if isinstance(mesh, (str, Path)) else ()
    check_output_dir(out, args.force, inputs)  # fail before the long stages
    beside = [] if args.quiet else meshes_beside(out)
    if beside:  # a folder of inputs is an easy place to write by mistake
        names = ", ".join(p.name for p in beside[:3]) + (", ..." if len(beside) > 3 else "")
        print(f"voroskel: warning: {out} holds "
              f"{counted(len(beside), 'mesh file')} ({names}): the outputs go beside "
              "them (voroskel batch on that folder still reads them and leaves this "
              "result's own files out)", file=sys.stderr)
    t0 = time.perf_counter()
    result = _with_progress(args, lambda progress: extract(mesh, params, progress=progress))
    paths = write_outputs(result, out, force=args.force, inputs=inputs,
                          vtp=getattr(args, "vtp", False))
    if args.quiet:  # errors only
        return 0
    from voroskel.result import feature_counts

    s = result.summary()
    f = s["features"]
    _say(result.warnings,
         f"{counted(s['mesh']['vertices'], 'vertex', 'vertices')} "
         f"({counted(s['mesh']['subdivision_rounds'], 'Loop round')}), {feature_counts(f)} "
         f"({f['method']} method, {s['mesh']['delaunay_backend']}), "
         f"{time.perf_counter() - t0:.1f} s", out, paths)
    return 0


def _with_progress(args: argparse.Namespace, run: Any) -> Any:
    """``run(progress)`` with the stage display of the command line (none with -q)."""
    from voroskel.cli import progress as display

    progress = display.stages(sys.stderr, args.quiet)
    try:
        return run(progress)
    finally:
        if progress is not None:
            progress.close()


def _say(warnings: Sequence[str], line: str, out: Path, paths: dict[str, Path]) -> None:
    """The warnings, the result line and the files written (not with -q)."""
    for w in warnings:
        print(f"voroskel: warning: {w}", file=sys.stderr)
    print(line)
    print(f"outputs written to {out.resolve()}/:")
    for p in paths.values():
        print(f"  {p.name}")


def _run_cloud(args: argparse.Namespace, path: Path, out: Path) -> int:
    """``extract`` on a point cloud (:func:`voroskel.cloud.extract_cloud`)."""
    from voroskel.cloud import extract_cloud
    from voroskel.output import (
        CLOUD_FILES,
        CLOUD_SURFACE_FILES,
        check_output_dir,
        output_files,
        write_cloud_outputs,
    )

    # the cloud's parameters are a section of Params (--cloud-*), and a cloud run's
    # summary.json records them there: --params repeats them
    params = Params.from_namespace(args)
    if getattr(args, "reconstruct", False):
        params = params.replace(cloud_reconstruct=True)
    every = tuple(dict.fromkeys((*CLOUD_FILES, *CLOUD_SURFACE_FILES,
                                 *output_files(vtp=True))))
    check_output_dir(out, args.force, (path,), files=every)  # fail before the long stages
    t0 = time.perf_counter()
    cloud = _with_progress(args, lambda progress: extract_cloud(
        path, params, use_normals=args.use_normals, progress=progress))
    paths = write_cloud_outputs(cloud, out, force=args.force, inputs=(path,))
    if args.quiet:
        return 0
    if getattr(args, "vtp", False):
        print("voroskel: warning: --vtp is not written for point clouds yet", file=sys.stderr)
    c = cloud.counts()
    merged = f" ({c['distinct_points']:,} distinct)" if c["merged_duplicates"] else ""
    rec = (f", {c['reconstructed_points']:,} in the Cocone surface"
           if cloud.result is not None or len(cloud.faces) else "")
    _say(cloud.warnings,
         f"{counted(c['points'], 'point')}{merged}{rec}; "
         f"{counted(c['ridge_points'], 'ridge point')} in "
         f"{counted(c['ridge_polylines'], 'polyline')}, "
         f"{counted(c['ravine_points'], 'ravine point')} in "
         f"{counted(c['ravine_polylines'], 'polyline')} ({params.method} method, "
         f"{cloud.poles.backend}), {time.perf_counter() - t0:.1f} s", out, paths)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``voroskel`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if hasattr(args, "func"):
            return int(args.func(args))
        if args.command == "extract":
            return _run(args, args.mesh, Path(args.output))
        from voroskel.datasets.shapes import demo_shape

        out = Path(args.output) if args.output else Path("voroskel-demo")
        return _run(args, demo_shape(), out)
    except VoroskelError as exc:
        print(f"voroskel: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        if args.command == "batch":
            print("voroskel: interrupted; the meshes that finished keep their outputs and "
                  "their rows in the batch summary, the others were stopped",
                  file=sys.stderr)
        else:
            print("voroskel: interrupted; no partial output was left", file=sys.stderr)
        return 130
    except MemoryError:
        print("voroskel: error: out of memory (try fewer --min-vertices or --subdivide 0)",
              file=sys.stderr)
        return 1
    except Exception as exc:  # a bug of ours: say so in one line, keep the trace for --debug
        if getattr(args, "debug", False):
            raise
        print(f"voroskel: internal error: {type(exc).__name__}: {exc} "
              "(rerun with --debug for the traceback, and please report it)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
