"""FEM check of the chain model with gmsh (mesh) and CalculiX (solver).

Pipeline, as three adapter verbs around one call: :func:`run_fem` builds the FEM model
of a core case (:func:`model_from_case`), meshes the clot (and artery) with 10-node
tetrahedra (:mod:`.mesh`), writes the CalculiX deck (:mod:`.deck`), runs ``ccx``
(:mod:`.runner`), reads the .dat results (:mod:`.results`) and writes a result folder;
:func:`compare_run` sets the chain model (``thrombosim.simulate``) beside it and the
paper's values (:mod:`.compare`).

Optional dependencies: ``pip install 'thrombosim[fem]'`` (gmsh, meshio) and the Debian
package ``calculix-ccx``.
"""

from thrombosim.fem.case_model import like_for_like_case, model_from_case
from thrombosim.fem.compare import compare_run, format_table
from thrombosim.fem.mesh import MeshGeometry, TetMesh, build_mesh, check_jacobians
from thrombosim.fem.model import (
    ElasticMaterial,
    FemModel,
    HyperelasticMaterial,
    Incrementation,
    MaterialZone,
)
from thrombosim.fem.options import MESH_LEVELS, PAPER_MOONEY_RIVLIN, FemSetup
from thrombosim.fem.pipeline import FemResult, run_fem

__all__ = [
    "MESH_LEVELS",
    "PAPER_MOONEY_RIVLIN",
    "ElasticMaterial",
    "FemModel",
    "FemResult",
    "FemSetup",
    "HyperelasticMaterial",
    "Incrementation",
    "MaterialZone",
    "MeshGeometry",
    "TetMesh",
    "build_mesh",
    "check_jacobians",
    "compare_run",
    "format_table",
    "like_for_like_case",
    "model_from_case",
    "run_fem",
]
