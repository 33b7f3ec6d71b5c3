"""``python -m thrombosim``: the same as the ``thrombosim`` command."""

import sys

from thrombosim.cli import main

sys.exit(main())
