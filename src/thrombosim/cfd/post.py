"""Reading a solved tip case: pressure drop, forces, swirl and its angular momentum flux.

The torque the rib gives the flow is measured by the angular momentum flux through
cross-sections (Moreau-type integral balance)

    J(z) = rho * integral over the section of (x u_y - y u_x) u_z dA      [N m],

which rises from 0 at the inlet along the ribbed length. By the moment balance of the
control volume between the inlet and z, J(z) equals minus the axial moment of the walls on
the fluid up to z (the viscous moment on the cut plane is negligible). The wall moment
itself, from the ``forces`` function objects, is the small difference of the rib's
pressure moment and the friction moment on the tube wall and is less accurate on coarse
meshes; both are reported, split by patch and by pressure / viscous part.

The mesh is made of layers z_k < z < z_{k+1} (see :mod:`thrombosim.cfd.mesh`), so section
integrals are layer averages: integral f dA ~ sum_cells f V / (z_{k+1} - z_k).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from thrombosim.cfd.runner import read_dat
from thrombosim.engines import import_optional
from thrombosim.errors import ExternalToolError


@dataclass(frozen=True)
class CellData:
    """Cell-centre fields of the final iteration (SI, pressure kinematic)."""

    centres: np.ndarray
    volumes: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray


@dataclass(frozen=True)
class SectionProfiles:
    """Section integrals along the tip, one value per mesh layer.

    Attributes
    ----------
    z : numpy.ndarray
        Layer mid-planes [m].
    area : numpy.ndarray
        Fluid section area [m^2].
    flow_rate : numpy.ndarray
        Axial volume flux [m^3/s] (checks continuity).
    pressure : numpy.ndarray
        Area-average pressure [Pa].
    angular_momentum_flux : numpy.ndarray
        J(z) about the axis [N m].
    swirl_number : numpy.ndarray
        J / (R * axial momentum flux) [-].
    """

    z: np.ndarray
    area: np.ndarray
    flow_rate: np.ndarray
    pressure: np.ndarray
    angular_momentum_flux: np.ndarray
    swirl_number: np.ndarray


@dataclass(frozen=True)
class WallLoads:
    """Axial force and moment of the fluid on each wall patch, final iteration.

    Attributes
    ----------
    force : dict
        ``{patch: (pressure, viscous)}`` axial force [N].
    moment : dict
        ``{patch: (pressure, viscous)}`` axial moment about the tip axis [N m].
    """

    force: dict[str, tuple[float, float]] = field(default_factory=dict)
    moment: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def total_force(self) -> float:
        """Axial force of the fluid on all walls [N]."""
        return float(sum(a + b for a, b in self.force.values()))

    @property
    def total_moment(self) -> float:
        """Axial moment of the fluid on all walls [N m]."""
        return float(sum(a + b for a, b in self.moment.values()))


def latest_time(case_dir: Path) -> Path:
    """The newest numbered time folder other than ``0``."""
    times = []
    for d in case_dir.iterdir():
        try:
            times.append((float(d.name), d))
        except ValueError:
            continue
    if not times:
        raise ExternalToolError("simpleFoam", f"wrote no result (no time folder in "
                                f"{case_dir.name})")
    return max(times)[1]


def read_cells(case_dir: Path) -> CellData:
    """Cell centres, volumes, U and p from the latest time (needs ``C`` and ``V`` written)."""
    foamlib = import_optional("foamlib", "cfd")
    t = latest_time(case_dir)

    def internal(name: str) -> np.ndarray:
        return np.asarray(foamlib.FoamFieldFile(t / name).internal_field, dtype=float)

    return CellData(centres=internal("C"), volumes=internal("V"), velocity=internal("U"),
                    pressure=internal("p"))


def section_profiles(cells: CellData, layer_edges: np.ndarray, density: float,
                     radius: float) -> SectionProfiles:
    """Layer-averaged section integrals along the tip (see the module notes).

    Parameters
    ----------
    cells : CellData
        Cell-centre fields of the final iteration.
    layer_edges : ndarray
        Axial edges of the mesh layers [m].
    density : float
        Blood density [kg/m^3] (OpenFOAM's pressure is kinematic).
    radius : float
        Lumen radius R, for the swirl number [m].

    Returns
    -------
    SectionProfiles
        One value per layer: area [m^2], flow rate [m^3/s], pressure [Pa], angular
        momentum flux J [N m] and swirl number [-].
    """
    z = cells.centres[:, 2]
    k = np.clip(np.searchsorted(layer_edges, z) - 1, 0, len(layer_edges) - 2)
    dz = np.diff(layer_edges)
    n = len(dz)
    x, y = cells.centres[:, 0], cells.centres[:, 1]
    u, v, w = cells.velocity.T
    vol = cells.volumes

    def integral(f: np.ndarray) -> np.ndarray:
        return np.bincount(k, weights=f * vol, minlength=n) / dz

    area = integral(np.ones_like(vol))
    flux = integral(w)
    p_mean = integral(cells.pressure) / area * density
    ang = density * integral((x * v - y * u) * w)
    axial = density * integral(w * w)
    return SectionProfiles(z=0.5 * (layer_edges[:-1] + layer_edges[1:]), area=area,
                           flow_rate=flux, pressure=p_mean, angular_momentum_flux=ang,
                           swirl_number=ang / (radius * axial))


def swirl_profile(cells: CellData, z_plane: float, layer_edges: np.ndarray, radius: float,
                  bins: int = 8) -> dict[str, np.ndarray]:
    """Azimuthal and axial velocity against radius in the layer containing ``z_plane``.

    Returns ``{"r": [m], "u_theta": [m/s], "u_z": [m/s]}``, volume-weighted averages in
    ``bins`` equal rings (empty rings are NaN).

    Parameters
    ----------
    cells : CellData
        Cell-centre fields of the final iteration.
    z_plane : float
        Axial position of the section [m].
    layer_edges : ndarray
        Axial edges of the mesh layers [m].
    radius : float
        Lumen radius R, the outer edge of the rings [m].
    bins : int
        Number of rings.

    Returns
    -------
    dict of ndarray
        ``r`` ring centres [m], ``u_theta`` and ``u_z`` [m/s].
    """
    k = int(np.clip(np.searchsorted(layer_edges, z_plane) - 1, 0, len(layer_edges) - 2))
    z = cells.centres[:, 2]
    sel = (z > layer_edges[k]) & (z < layer_edges[k + 1])
    x, y = cells.centres[sel, 0], cells.centres[sel, 1]
    r = np.hypot(x, y)
    u, v, w = cells.velocity[sel].T
    ut = (x * v - y * u) / np.where(r > 0, r, 1.0)
    vol = cells.volumes[sel]
    edges = np.linspace(0.0, radius, bins + 1)
    j = np.clip(np.searchsorted(edges, r) - 1, 0, bins - 1)
    wsum = np.bincount(j, weights=vol, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        return {"r": 0.5 * (edges[:-1] + edges[1:]),
                "u_theta": np.bincount(j, weights=ut * vol, minlength=bins) / wsum,
                "u_z": np.bincount(j, weights=w * vol, minlength=bins) / wsum}


def wall_loads(case_dir: Path) -> WallLoads:
    """Pressure and viscous axial force and moment on each wall patch (last iteration)."""
    loads = WallLoads()
    for d in sorted((case_dir / "postProcessing").glob("forces_*")):
        patch = d.name.removeprefix("forces_")
        f = read_dat(d / "0" / "force.dat")
        m = read_dat(d / "0" / "moment.dat")
        loads.force[patch] = (float(f[-1, 6]), float(f[-1, 9]))
        loads.moment[patch] = (float(m[-1, 6]), float(m[-1, 9]))
    return loads


def patch_pressure(case_dir: Path, patch: str, density: float) -> float:
    """Area-average pressure of ``inlet`` or ``outlet`` at the last iteration [Pa].

    Parameters
    ----------
    case_dir : Path
        OpenFOAM case folder (with ``postProcessing``).
    patch : str
        ``"inlet"`` or ``"outlet"``.
    density : float
        Blood density [kg/m^3], to turn the kinematic pressure into Pa.

    Returns
    -------
    float
        Area-average pressure of the patch [Pa].
    """
    p = read_dat(case_dir / "postProcessing" / f"p_{patch}" / "0" / "surfaceFieldValue.dat")
    return float(p[-1, 1]) * density


def hagen_poiseuille_gradient(viscosity: float, flow_rate: float, radius: float) -> float:
    """Fully developed pressure gradient of a tube, 8 mu Q / (pi R^4) [Pa/m].

    Parameters
    ----------
    viscosity : float
        Dynamic viscosity mu [Pa s].
    flow_rate : float
        Volume flow Q [m^3/s].
    radius : float
        Tube radius R [m].

    Returns
    -------
    float
        Pressure gradient magnitude -dp/dz [Pa/m].
    """
    return 8.0 * viscosity * flow_rate / (math.pi * radius**4)
