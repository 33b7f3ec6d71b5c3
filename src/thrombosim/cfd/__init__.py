"""CFD of catheter tips (OpenFOAM via foamlib, meshes from gmsh): swirl, torque, pressure drop.

Pipeline: :mod:`.options` (validated run parameters, Reynolds check) -> :mod:`.mesh`
(hexahedral tip mesh) -> :mod:`.case` (simpleFoam case) -> :mod:`.runner` (serial run,
torque-based stop, residuals) -> :mod:`.post` (section integrals, wall loads) -> results
folder (:func:`thrombosim.cfd.pipeline.run_tip_cfd`). :mod:`.sweep` runs the calibration
grid of the helix swirl torque and :mod:`.fit` fits its power law. gmsh and foamlib are
the ``cfd`` extra; OpenFOAM is the Debian package ``openfoam``.

This package module imports nothing, so that ``thrombosim.cfd.cli`` stays light; import
the pieces from their modules (``from thrombosim.cfd.pipeline import run_tip_cfd``).
"""
