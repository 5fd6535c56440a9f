"""Command-line options that every ``voroskel`` subcommand shares.

``--force``, ``--quiet``, ``--debug`` and one option per :class:`voroskel.params.Params`
field; :func:`add_output_options` adds the options of the commands that write results
(``--vtp``). Subcommands living in their own modules (``batch``, ``view``) build their
parsers with :func:`add_common_options` and read the parameters back with
:meth:`Params.from_namespace`, so no module needs :mod:`voroskel.cli` itself. Nothing
here imports a geometry library.
"""

from __future__ import annotations

import argparse

from voroskel.params import Params


def add_common_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--force``, ``--quiet``, ``--debug`` and every ``Params`` option to ``parser``."""
    parser.add_argument("-f", "--force", action="store_true",
                        help="replace outputs that already exist")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="print errors only (no progress, warnings or result lines; "
                        "the warnings stay in summary.json)")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of unexpected errors")
    Params.add_arguments(parser)


def add_output_options(parser: argparse.ArgumentParser) -> None:
    """Add the options of what a result folder holds (``--vtp``) to ``parser``."""
    parser.add_argument("--vtp", action="store_true",
                        help="also write the result as VTK XML PolyData for ParaView and "
                        "pyvista: surface.vtp, inner_skeleton.vtp, outer_skeleton.vtp, "
                        "ridges.vtp, ravines.vtp (radius NaN where the pole is undefined)")
