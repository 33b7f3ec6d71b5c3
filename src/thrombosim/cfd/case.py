"""OpenFOAM case of a tip: laminar, steady, incompressible (simpleFoam), written with foamlib.

Blood is Newtonian with density rho and viscosity mu; simpleFoam solves for the kinematic
pressure p / rho with nu = mu / rho, so pressures read back are multiplied by rho. The inlet
(the tip opening, z = 0) carries the flow rate Q, either as a uniform velocity
(``flowRateInletVelocity``) or as the fully developed Poiseuille profile
u = 2 U (1 - r^2 / R^2) written face by face (the Debian build has no wmake, so no coded
boundary condition), rescaled so that the discrete flux is exactly Q. The outlet holds the
reference pressure 0; the walls are no-slip.

Function objects record, every iteration, the force and moment on each wall patch split
into pressure and viscous parts (``forces``, moment about the tip axis) and the area-average
pressure of the inlet and outlet (``surfaceFieldValue``): the runner judges convergence on
them.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from thrombosim.cfd.options import CfdSetup
from thrombosim.engines import import_optional

log = logging.getLogger(__name__)

WALLS = ("wall_tube", "wall_rib")

_HEADER = {"version": 2.0, "format": "ascii"}


def _write_dict(path: Path, obj: str, entries: dict, cls: str = "dictionary") -> None:
    foamlib = import_optional("foamlib", "cfd")
    path.parent.mkdir(parents=True, exist_ok=True)
    f = foamlib.FoamFile(path)
    with f:
        f["FoamFile"] = {**_HEADER, "class": cls, "object": obj}
        for key, value in entries.items():
            f[key] = value


def control_dict(setup: CfdSetup, patches: tuple[str, ...]) -> dict:
    """Entries of ``system/controlDict`` with the monitoring function objects."""
    functions: dict = {}
    for wall in WALLS:
        if wall in patches:
            functions[f"forces_{wall}"] = {
                "type": "forces", "libs": ['"libforces.so"'], "writeControl": "timeStep",
                "writeInterval": 1, "log": False, "patches": [wall], "rho": "rhoInf",
                "rhoInf": setup.density, "CofR": [0.0, 0.0, 0.0]}
    for patch in ("inlet", "outlet"):
        functions[f"p_{patch}"] = {
            "type": "surfaceFieldValue", "libs": ['"libfieldFunctionObjects.so"'],
            "writeControl": "timeStep", "writeInterval": 1, "log": False,
            "writeFields": False, "regionType": "patch", "name": patch,
            "operation": "areaAverage", "fields": ["p"]}
    return {
        "application": "simpleFoam", "startFrom": "startTime", "startTime": 0,
        "stopAt": "endTime", "endTime": setup.max_iterations, "deltaT": 1,
        "writeControl": "timeStep", "writeInterval": setup.max_iterations,
        "purgeWrite": 0, "writeFormat": "ascii", "writePrecision": 10,
        "writeCompression": False, "timeFormat": "general", "timePrecision": 6,
        "runTimeModifiable": True,
        "OptimisationSwitches": {"fileModificationSkew": 0},
        "functions": functions,
    }


def fv_schemes() -> dict:
    """Second-order steady schemes (bounded linear-upwind convection)."""
    return {
        "ddtSchemes": {"default": "steadyState"},
        "gradSchemes": {"default": ("Gauss", "linear")},
        "divSchemes": {"default": "none",
                       "div(phi,U)": ("bounded", "Gauss", "linearUpwind", "grad(U)"),
                       "div((nuEff*dev2(T(grad(U)))))": ("Gauss", "linear")},
        "laplacianSchemes": {"default": ("Gauss", "linear", "limited", "corrected", 0.5)},
        "interpolationSchemes": {"default": "linear"},
        "snGradSchemes": {"default": ("limited", "corrected", 0.5)},
    }


def fv_solution() -> dict:
    """SIMPLEC (``consistent``) with GAMG for pressure."""
    return {
        "solvers": {
            "p": {"solver": "GAMG", "smoother": "GaussSeidel", "tolerance": 1e-9,
                  "relTol": 0.05},
            "U": {"solver": "smoothSolver", "smoother": "symGaussSeidel",
                  "tolerance": 1e-10, "relTol": 0.1},
        },
        "SIMPLE": {"nNonOrthogonalCorrectors": 1, "consistent": True,
                   "residualControl": {"p": 1e-7, "U": 1e-8}},
        "relaxationFactors": {"equations": {"U": 0.9, '".*"': 0.9}},
    }


def read_patch_faces(case_dir: Path, patch: str) -> tuple[np.ndarray, np.ndarray]:
    """Face centres and area vectors of a patch from ``constant/polyMesh`` [m, m^2].

    Faces are split into triangles around their vertex average, as OpenFOAM does.
    """
    foamlib = import_optional("foamlib", "cfd")
    mesh = case_dir / "constant" / "polyMesh"
    boundary = dict(foamlib.FoamFile(mesh / "boundary")[None])
    entry = boundary[patch]
    start, n = int(entry["startFace"]), int(entry["nFaces"])
    points = np.asarray(foamlib.FoamFile(mesh / "points")[None], dtype=float)
    faces = foamlib.FoamFile(mesh / "faces")[None][start:start + n]
    centres = np.empty((n, 3))
    areas = np.empty((n, 3))
    for i, face in enumerate(faces):
        xyz = points[np.asarray(face, dtype=int)]
        mid = xyz.mean(axis=0)
        a = xyz - mid
        b = np.roll(xyz, -1, axis=0) - mid
        tri = 0.5 * np.cross(a, b)
        tri_c = (xyz + np.roll(xyz, -1, axis=0) + mid) / 3.0
        mag = np.linalg.norm(tri, axis=1)
        areas[i] = tri.sum(axis=0)
        centres[i] = (tri_c * mag[:, None]).sum(axis=0) / mag.sum()
    return centres, areas


def poiseuille_inlet(centres: np.ndarray, areas: np.ndarray, radius: float,
                     flow_rate: float) -> np.ndarray:
    """Fully developed inlet velocities u_z = 2 U (1 - r^2/R^2), flux scaled to Q [m/s].

    The inlet normal points out of the domain (-z), so the inflow flux is
    -sum(u . S_f); the profile is scaled so that it equals ``flow_rate`` exactly.

    Parameters
    ----------
    centres : ndarray (n, 3)
        Centres of the inlet faces [m].
    areas : ndarray (n, 3)
        Face area vectors, pointing out of the domain [m^2].
    radius : float
        Lumen radius R [m].
    flow_rate : float
        Volume flow Q [m^3/s].

    Returns
    -------
    ndarray (n, 3)
        Velocity of every inlet face [m/s] (axial component only).
    """
    r2 = centres[:, 0] ** 2 + centres[:, 1] ** 2
    shape = np.clip(1.0 - r2 / radius**2, 0.0, None)
    flux = -(shape * areas[:, 2]).sum()
    u = np.zeros_like(centres)
    u[:, 2] = shape * flow_rate / flux
    return u


def set_wall_patches(case_dir: Path) -> None:
    """Type the wall patches as ``wall`` (gmshToFoam writes every patch as ``patch``)."""
    foamlib = import_optional("foamlib", "cfd")
    f = foamlib.FoamFile(case_dir / "constant" / "polyMesh" / "boundary")
    entries = f[None]
    out = []
    for name, d in entries:
        d = dict(d)
        if name in WALLS:
            d["type"] = "wall"
            d["physicalType"] = "wall"
        out.append((name, d))
    f[None] = out


def write_case(case_dir: Path, setup: CfdSetup, radius: float,
               patches: tuple[str, ...]) -> None:
    """Write ``system``, ``constant`` (except the mesh) and ``0`` of the case.

    Needs ``constant/polyMesh`` already there (the parabolic inlet is computed on the
    inlet faces).

    Parameters
    ----------
    case_dir : Path
        Case folder.
    setup : CfdSetup
        Flow, fluid and solver settings.
    radius : float
        Lumen radius, for the inlet profile and the initial field [m].
    patches : tuple of str
        Patch names of the mesh.
    """
    foamlib = import_optional("foamlib", "cfd")
    _write_dict(case_dir / "system" / "controlDict", "controlDict", control_dict(setup, patches))
    _write_dict(case_dir / "system" / "fvSchemes", "fvSchemes", fv_schemes())
    _write_dict(case_dir / "system" / "fvSolution", "fvSolution", fv_solution())
    _write_dict(case_dir / "constant" / "transportProperties", "transportProperties",
                {"transportModel": "Newtonian",
                 "nu": foamlib.FoamFile.Dimensioned(setup.kinematic_viscosity,
                                                    [0, 2, -1, 0, 0, 0, 0], "nu")})
    _write_dict(case_dir / "constant" / "turbulenceProperties", "turbulenceProperties",
                {"simulationType": "laminar"})
    u_mean = setup.flow_rate / (math.pi * radius**2)
    if setup.inlet_profile == "uniform":
        inlet_u = {"type": "flowRateInletVelocity",
                   "volumetricFlowRate": ("constant", setup.flow_rate),
                   "value": [0.0, 0.0, 0.0]}
    else:
        centres, areas = read_patch_faces(case_dir, "inlet")
        u = poiseuille_inlet(centres, areas, radius, setup.flow_rate)
        inlet_u = {"type": "fixedValue", "value": u}
    u_bc = {"inlet": inlet_u, "outlet": {"type": "zeroGradient"}}
    p_bc = {"inlet": {"type": "zeroGradient"},
            "outlet": {"type": "fixedValue", "value": 0.0}}
    for wall in WALLS:
        if wall in patches:
            u_bc[wall] = {"type": "noSlip"}
            p_bc[wall] = {"type": "zeroGradient"}
    _write_field(case_dir / "0" / "U", "volVectorField", [0, 1, -1, 0, 0, 0, 0],
                 [0.0, 0.0, u_mean], u_bc)
    _write_field(case_dir / "0" / "p", "volScalarField", [0, 2, -2, 0, 0, 0, 0], 0.0, p_bc)
    log.debug("case written in %s", case_dir)


def _write_field(path: Path, cls: str, dims: list, internal, boundary: dict) -> None:
    foamlib = import_optional("foamlib", "cfd")
    path.parent.mkdir(parents=True, exist_ok=True)
    f = foamlib.FoamFieldFile(path)
    with f:
        f["FoamFile"] = {**_HEADER, "class": cls, "object": path.name}
        f.dimensions = foamlib.FoamFile.DimensionSet(*dims)
        f.internal_field = internal
        f.boundary_field = boundary
