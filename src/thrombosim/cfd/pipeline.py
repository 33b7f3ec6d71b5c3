"""One tip CFD run end to end: mesh, case, solve, read, write results atomically.

:func:`run_tip_cfd` is the entry point used by the CLI and by the sweep. Everything is
built in a hidden temporary folder next to the output and renamed to the output folder
only when the results are written, so a failed run leaves no half-written result folder.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from thrombosim.cfd import post
from thrombosim.cfd.case import _write_dict, control_dict, set_wall_patches, write_case
from thrombosim.cfd.mesh import TipMesh, build_tip_mesh
from thrombosim.cfd.options import CfdSetup
from thrombosim.cfd.runner import SolverRun, check_openfoam, gmsh_to_foam, run_simple, run_tool
from thrombosim.helix import HelixGeometry

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TipCfdResult:
    """Results of one tip run.

    Attributes
    ----------
    summary : dict
        Scalars in SI, keys suffixed with their unit (see :func:`summarize`).
    profiles : post.SectionProfiles
        Section integrals along the tip.
    swirl : dict
        ``{"rib_end": profile, "outlet": profile}`` from :func:`post.swirl_profile`.
    section : dict
        Cell centres ``x``, ``y`` [m] and ``u_theta`` [m/s] in the layer at the rib end,
        for the section plot.
    path : Path or None
        Output folder.
    """

    summary: dict[str, Any]
    profiles: post.SectionProfiles
    swirl: dict[str, dict[str, np.ndarray]]
    section: dict[str, np.ndarray]
    path: Path | None = None


def _rib_end_z(mesh: TipMesh) -> float:
    """A plane just inside the end of the ribbed length [m]."""
    k = int(np.searchsorted(mesh.layer_edges, mesh.rib_end - 1e-12)) - 1
    k = max(k, 0)
    return 0.5 * (mesh.layer_edges[k] + mesh.layer_edges[k + 1])


def summarize(geometry: HelixGeometry, setup: CfdSetup, mesh: TipMesh, run: SolverRun,
              profiles: post.SectionProfiles, loads: post.WallLoads,
              pressure_drop: float) -> dict[str, Any]:
    """Scalar results with units in the key names.

    ``torque_Nm`` is the angular momentum flux at the end of the ribbed length, the torque
    the rib puts into the flow; ``torque_per_force_m`` divides it by the axial force of
    the fluid on the walls, and ``torsion_ratio`` = T / (F R).
    """
    R = geometry.radius
    z_end = _rib_end_z(mesh)
    k_end = int(np.argmin(np.abs(profiles.z - z_end)))
    torque = float(profiles.angular_momentum_flux[k_end])
    force = loads.total_force
    wall = {f"wall_moment_{p}_{part}_Nm": v
            for p, (pr, vi) in loads.moment.items() for part, v in (("pressure", pr),
                                                                     ("viscous", vi))}
    return {
        "cells": mesh.cells,
        "cells_around": mesh.cells_around,
        "layers": len(mesh.layer_edges) - 1,
        "iterations": run.iterations,
        "converged": run.converged,
        "stop_reason": run.reason,
        "solver_runtime_s": round(run.runtime, 2),
        "reynolds": setup.reynolds_number(geometry.inner_diameter),
        "rib_height_m": geometry.rib_height,
        "pitch_m": geometry.pitch,
        "rib_width_m": geometry.rib_width,
        "starts": geometry.starts,
        "rib_length_m": geometry.rib_length,
        "inner_diameter_m": geometry.inner_diameter,
        "flow_rate_m3s": setup.flow_rate,
        "density_kgm3": setup.density,
        "viscosity_Pas": setup.viscosity,
        "inlet_profile": setup.inlet_profile,
        "pressure_drop_Pa": pressure_drop,
        "axial_force_N": force,
        "torque_Nm": torque,
        "torque_outlet_Nm": float(profiles.angular_momentum_flux[-1]),
        "wall_moment_Nm": loads.total_moment,
        **wall,
        # moment balance of the whole domain: the outlet flux J_out equals minus the fluid's
        # moment on the walls; the error shrinks with refinement (the wall moment is a
        # small difference of rib pressure and tube friction moments)
        "moment_balance_error": ((profiles.angular_momentum_flux[-1] + loads.total_moment)
                                 / abs(torque) if torque != 0 else float("nan")),
        "torque_per_force_m": torque / force if force else float("nan"),
        "torsion_ratio": torque / (force * R) if force else float("nan"),
        "swirl_number_rib_end": float(profiles.swirl_number[k_end]),
        "max_flow_rate_error": float(np.max(np.abs(profiles.flow_rate / setup.flow_rate - 1))),
    }


def run_tip_cfd(geometry: HelixGeometry, setup: CfdSetup, output: str | os.PathLike,
                keep_case: bool = True, figures: bool = True) -> TipCfdResult:
    """Mesh, solve and post-process one tip; write results into ``output``.

    Parameters
    ----------
    geometry : HelixGeometry
        Tip geometry (``rib_height = 0``: straight tube).
    setup : CfdSetup
        Flow, fluid, mesh and solver control.
    output : path-like
        Result folder: ``results.json``, ``along.csv``, ``swirl.csv``, ``tip_cfd.png``
        and, with ``keep_case``, the OpenFOAM case in ``case/``. Replaced if it exists.
    keep_case : bool
        Keep the OpenFOAM case (fields, logs) in the output.
    figures : bool
        Write the figure (matplotlib).

    Raises
    ------
    ExternalToolError
        gmsh or OpenFOAM missing or failing (with the log tail).
    """
    check_openfoam()
    from thrombosim.cfd.mesh import _import_gmsh

    _import_gmsh()
    out = Path(output).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        case_dir = tmp / "case"
        (case_dir / "system").mkdir(parents=True)
        result = _solve(geometry, setup, case_dir)
        _write_outputs(result, tmp, figures)
        if not keep_case:
            shutil.rmtree(case_dir)
        _replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return TipCfdResult(summary=result.summary, profiles=result.profiles, swirl=result.swirl,
                        section=result.section, path=out)


def _solve(geometry: HelixGeometry, setup: CfdSetup, case_dir: Path) -> TipCfdResult:
    mesh = build_tip_mesh(geometry, setup, case_dir / "tip.msh")
    # gmshToFoam needs a controlDict to start; write_case rewrites it with the monitors
    _write_dict(case_dir / "system" / "controlDict", "controlDict", control_dict(setup, ()))
    gmsh_to_foam(mesh.path, case_dir)
    set_wall_patches(case_dir)
    write_case(case_dir, setup, geometry.radius, mesh.patches)
    u_mean = setup.flow_rate / (math.pi * geometry.radius**2)
    run = run_simple(case_dir, setup, setup.density * setup.flow_rate * u_mean * geometry.radius)
    run_tool(["postProcess", "-func", "writeCellCentres", "-latestTime"], case_dir,
             "writeCellCentres", 600)
    run_tool(["postProcess", "-func", "writeCellVolumes", "-latestTime"], case_dir,
             "writeCellVolumes", 600)
    cells = post.read_cells(case_dir)
    R = geometry.radius
    profiles = post.section_profiles(cells, mesh.layer_edges, setup.density, R)
    loads = post.wall_loads(case_dir)
    dp = (post.patch_pressure(case_dir, "inlet", setup.density)
          - post.patch_pressure(case_dir, "outlet", setup.density))
    summary = summarize(geometry, setup, mesh, run, profiles, loads, dp)
    z_end = _rib_end_z(mesh)
    swirl = {"rib_end": post.swirl_profile(cells, z_end, mesh.layer_edges, R),
             "outlet": post.swirl_profile(cells, mesh.layer_edges[-2], mesh.layer_edges, R)}
    k = int(np.clip(np.searchsorted(mesh.layer_edges, z_end) - 1, 0,
                    len(mesh.layer_edges) - 2))
    z = cells.centres[:, 2]
    sel = (z > mesh.layer_edges[k]) & (z < mesh.layer_edges[k + 1])
    x, y = cells.centres[sel, 0], cells.centres[sel, 1]
    r = np.hypot(x, y)
    ut = (x * cells.velocity[sel, 1] - y * cells.velocity[sel, 0]) / np.where(r > 0, r, 1)
    turn = 2 * math.pi * (z_end - mesh.rib_start) / geometry.pitch
    centres = turn + 2 * math.pi * np.arange(geometry.starts) / geometry.starts
    section = {"x": x, "y": y, "u_theta": ut, "u_z": cells.velocity[sel, 2],
               "z": np.array([z_end]), "rib_start": np.array([mesh.rib_start]),
               "rib_end": np.array([mesh.rib_end]), "radius": np.array([R]),
               "rib_inner_radius": np.array([R - geometry.rib_height]),
               "rib_centres": centres,
               "rib_half_angle": np.array([math.pi * geometry.rib_width / geometry.pitch])}
    log.info("tip CFD: %d cells, %d iterations in %.1f s, torque %.4g N m, dp %.4g Pa",
             mesh.cells, run.iterations, run.runtime, summary["torque_Nm"], dp)
    return TipCfdResult(summary=summary, profiles=profiles, swirl=swirl, section=section)


def _write_outputs(result: TipCfdResult, folder: Path, figures: bool) -> None:
    with open(folder / "results.json", "w") as f:
        json.dump(result.summary, f, indent=2)
    p = result.profiles
    with open(folder / "along.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["z_m", "area_m2", "flow_rate_m3s", "pressure_Pa",
                    "angular_momentum_flux_Nm", "swirl_number"])
        for row in zip(p.z, p.area, p.flow_rate, p.pressure, p.angular_momentum_flux,
                       p.swirl_number, strict=True):
            w.writerow([f"{v:.9g}" for v in row])
    with open(folder / "swirl.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["plane", "r_m", "u_theta_ms", "u_z_ms"])
        for plane, prof in result.swirl.items():
            for row in zip(prof["r"], prof["u_theta"], prof["u_z"], strict=True):
                w.writerow([plane, *(f"{v:.9g}" for v in row)])
    if figures:
        from thrombosim.cfd.plots import tip_figure

        fig = tip_figure(result)
        fig.savefig(folder / "tip_cfd.png", dpi=120)
        import matplotlib.pyplot as plt

        plt.close(fig)


def _replace_dir(src: Path, dst: Path) -> None:
    """Move ``src`` to ``dst``, replacing an existing ``dst`` only once ``src`` is complete."""
    if dst.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{dst.name}.old-", dir=dst.parent))
        os.replace(dst, old / "x")
        os.replace(src, dst)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(src, dst)


def load_result_summary(folder: str | os.PathLike) -> dict[str, Any]:
    """The ``results.json`` summary of a finished run."""
    with open(Path(folder) / "results.json") as f:
        return json.load(f)


__all__ = ["TipCfdResult", "run_tip_cfd", "summarize", "load_result_summary"]
