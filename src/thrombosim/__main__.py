"""``python -m thrombosim``: the same as the ``thrombosim`` command."""

from thrombosim.cli import run

run()
