"""FEM check of the chain model with gmsh (mesh) and CalculiX (solver).

Pipeline, as three adapter verbs around one call: :func:`run_fem` builds the FEM model
of a core case (:func:`model_from_case`), meshes the clot (and artery) with 10-node
tetrahedra (:mod:`.mesh`), writes the CalculiX deck (:mod:`.deck`), runs ``ccx``
(:mod:`.runner`), reads the .dat results (:mod:`.results`) and writes a result folder;
:func:`compare_run` sets the chain model (``thrombosim.simulate``) beside it and the
paper's values (:mod:`.compare`).

Optional dependencies: ``pip install 'thrombosim[fem]'`` (gmsh, meshio) and the Debian
package ``calculix-ccx``.

The names below are imported on first use, so that ``thrombosim.fem.cli`` (the command
line) loads without numpy or any engine.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "like_for_like_case": "case_model",
    "model_from_case": "case_model",
    "fem_material": "case_model",
    "compare_run": "compare",
    "format_table": "compare",
    "MeshGeometry": "mesh",
    "TetMesh": "mesh",
    "build_mesh": "mesh",
    "check_jacobians": "mesh",
    "ElasticMaterial": "model",
    "FemModel": "model",
    "HyperelasticMaterial": "model",
    "Incrementation": "model",
    "MaterialZone": "model",
    "MESH_LEVELS": "options",
    "PAPER_MOONEY_RIVLIN": "options",
    "FemSetup": "options",
    "FemResult": "pipeline",
    "run_fem": "pipeline",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
