"""CFD of catheter tips (OpenFOAM via foamlib, meshes from gmsh): swirl, torque, pressure drop.

Pipeline: :mod:`.mesh` (hexahedral tip mesh) -> :mod:`.case` (simpleFoam case) ->
:mod:`.runner` (serial run, torque-based stop) -> :mod:`.post` (section integrals, wall
loads) -> results folder (:func:`run_tip_cfd`). :mod:`.sweep` builds the calibration table
of the helix torque correlation. gmsh and foamlib are the ``cfd`` extra; OpenFOAM is the
Debian package ``openfoam``.
"""

from thrombosim.cfd.options import RESOLUTIONS, CfdSetup
from thrombosim.cfd.pipeline import TipCfdResult, run_tip_cfd

__all__ = ["CfdSetup", "RESOLUTIONS", "TipCfdResult", "run_tip_cfd"]
