"""Shared fixtures of the FEM tests: small meshes and models (SI units).

Tests marked ``fem`` run the engines and are skipped, with the reason, when CalculiX
(``ccx``), gmsh or meshio is missing.
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

from thrombosim.fem.mesh import MeshGeometry, build_mesh
from thrombosim.fem.model import FemModel, HyperelasticMaterial, MaterialZone

#: The paper's Mooney-Rivlin constants read as kPa [Pa].
C10, C01 = 4.0e3, 2.5e3


def missing_engines() -> list[str]:
    """The FEM engines that are not installed (empty when all are)."""
    missing = [] if shutil.which("ccx") else ["CalculiX (ccx)"]
    missing += [m for m in ("gmsh", "meshio") if importlib.util.find_spec(m) is None]
    return missing


def pytest_collection_modifyitems(config, items):
    """Skip the ``fem``-marked tests, naming what is missing, unless every engine is there."""
    missing = missing_engines()
    if not missing:
        return
    skip = pytest.mark.skip(reason="FEM engines not installed: " + ", ".join(missing))
    here = Path(__file__).parent
    for item in items:
        if here in item.path.parents and item.get_closest_marker("fem") is not None:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def geometry():
    """10 mm x 3 mm clot held over its distal 6 mm."""
    pytest.importorskip("gmsh")
    return MeshGeometry(clot_length=10e-3, clot_diameter=3e-3, contact_length=6e-3)


@pytest.fixture(scope="session")
def coarse_mesh(geometry):
    """Coarse straight-sided mesh of the clot (1 mm elements)."""
    return build_mesh(geometry, 1.0e-3, curved=False)


@pytest.fixture()
def mr_model(geometry):
    """Bonded model with one Mooney-Rivlin zone and a small load."""
    mat = HyperelasticMaterial(C10, C01, poisson_ratio=0.49, density=1050.0)
    return FemModel(geometry, (MaterialZone(mat, 0.0, geometry.clot_length),), force=1e-3,
                    output_points=4)
