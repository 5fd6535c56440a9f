"""Silencing what compiled libraries print past Python's streams.

libigl's readers, OpenMesh and TetGen write warnings straight to the process's file
descriptors 1 and 2, without newlines, in the middle of our own one-line messages.
Our messages say what went wrong; theirs only garble the terminal.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def silenced_c_output() -> Iterator[None]:
    """Swallow what C/C++ code prints to stdout and stderr inside the ``with`` block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)
