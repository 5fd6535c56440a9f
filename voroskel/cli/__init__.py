"""The command line: ``voroskel extract | batch | view | plot | demo``.

:mod:`voroskel.cli.app` builds the parser and runs a subcommand; the subcommands living
in their own modules (:mod:`voroskel.cli.batch`, :mod:`voroskel.cli.viewer`,
:mod:`voroskel.cli.plots`) add their parsers there. Nothing below this package imports
it.
"""

from voroskel.cli.app import build_parser, main

__all__ = ["build_parser", "main"]
