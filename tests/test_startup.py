"""Start-up: the quick commands import none of the numerics or engines."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("numba", "xarray", "matplotlib", "scipy", "pint", "gmsh", "foamlib", "meshio")
PROBE = """
import sys
from thrombosim.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print("HEAVY:" + ",".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize("argv", [["--version"], ["presets"], ["--help"], ["run", "--help"]])
def test_quick_commands_import_no_heavy_module(argv):
    res = subprocess.run([sys.executable, "-c", PROBE.format(argv=argv, heavy=HEAVY)],
                         capture_output=True, text=True, check=True, timeout=60)
    assert res.stdout.strip().splitlines()[-1] == "HEAVY:"


def test_reference_needs_only_the_unit_registry():
    res = subprocess.run([sys.executable, "-c", PROBE.format(argv=["reference"],
                                                            heavy=("numba", "xarray",
                                                                   "matplotlib", "gmsh"))],
                         capture_output=True, text=True, check=True, timeout=60)
    assert res.stdout.strip().splitlines()[-1] == "HEAVY:"
