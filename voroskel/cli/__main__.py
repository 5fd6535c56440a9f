"""``python -m voroskel.cli``: the same as the ``voroskel`` command."""

import sys

from voroskel.cli.app import main

sys.exit(main())
