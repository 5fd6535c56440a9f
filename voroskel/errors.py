"""Exceptions raised by voroskel.

Every failure that a user's input can cause (a file, a mesh, a parameter, an argument
of a public stage function) is a :class:`VoroskelError` with a one-line message naming
the problem; the command line prints it and exits with 2. Any other exception is a bug
of voroskel.
"""


class VoroskelError(Exception):
    """Base class of every error voroskel raises on purpose."""


class InputError(VoroskelError, ValueError):
    """The input mesh, file or parameter cannot be processed as given."""


class MeshReadError(InputError):
    """A mesh file is missing, unreadable, empty or not a triangle mesh."""


class DegenerateInputError(InputError):
    """The points span no volume (coplanar, collinear, too few), so no Delaunay exists."""


class OutputError(VoroskelError, OSError):
    """An output cannot be written (exists without --force, or would overwrite an input)."""


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` and ``noun`` in the number it takes, for messages: ``counted(1, "edge")`` is
    "1 edge", ``counted(2, "edge")`` "2 edges", ``counted(3, "vertex", "vertices")``
    "3 vertices"; thousands are separated (``1,024 edges``)."""
    return f"{n:,} {noun if n == 1 else (plural or noun + 's')}"
