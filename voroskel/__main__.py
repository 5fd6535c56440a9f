"""``python -m voroskel``: the same as the ``voroskel`` command."""

import sys

from voroskel.cli import main

sys.exit(main())
