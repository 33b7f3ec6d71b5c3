"""Constants, skip markers and utilities shared by the tip CFD tests and make_reference.py.

(A uniquely named module: ``from conftest import ...`` would clash with the other test
folders' conftest modules.)
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

#: Reference helix of the tests and of ``make_reference.py``: 2 mm lumen, 0.3 mm rib,
#: 5 mm pitch, 10 mm ribbed + 5 mm plain, 2 mL/s of blood (Re ~ 390).
REFERENCE_HELIX = dict(inner_diameter=2e-3, rib_height=0.3e-3, pitch=5e-3, rib_width=0.3e-3,
                       starts=1, rib_length=10e-3)

#: A tip small enough to mesh and solve in a few seconds (16 cells around, 4 mm long).
TINY_TIP = ["--rib-length", "3 mm", "--outlet-length", "1 mm", "--cells-around", "16"]


def have_gmsh() -> bool:
    """The gmsh wheel imports (it needs the GL/X libraries: OSError without them)."""
    try:
        import gmsh  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


#: skip a test where gmsh cannot be imported
needs_gmsh = pytest.mark.skipif(not have_gmsh(), reason="needs gmsh")


def have_engines() -> bool:
    try:
        import foamlib  # noqa: F401
    except ImportError:
        return False
    return have_gmsh() and all(shutil.which(t) for t in ("gmshToFoam", "simpleFoam",
                                                         "postProcess"))


needs_engines = pytest.mark.skipif(not have_engines(), reason="needs gmsh, foamlib and OpenFOAM")


def run_cli(args: list[str], cwd: Path, path_env: str | None = None,
            timeout: float = 600) -> subprocess.CompletedProcess:
    """``python -m thrombosim ARGS`` in ``cwd``; ``path_env`` replaces PATH (engines hidden)."""
    env = dict(os.environ)
    if path_env is not None:
        env["PATH"] = path_env
    return subprocess.run([sys.executable, "-m", "thrombosim", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)


def tree_digest(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` by relative path (to show it is untouched)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}
