"""Calibration sweep of the helix torque and its power-law correlation.

Runs :func:`~thrombosim.cfd.pipeline.run_tip_cfd` over a grid of rib heights h, pitches P
and flow rates Q and fits

    J = a * h^b * (2 pi R / P)^c * Q^d        [N m; h in m, Q in m^3/s]

by linear least squares on log J (J: angular momentum flux at the end of the rib, the
torque the rib gives the flow). 2 pi R / P = tan of the rib's angle to the tip axis. The
misfit is reported as the RMS and maximum of J_fit / J - 1 over the table.

The table the package ships (``thrombosim/data/cfd/helix_torque_table.csv``) is written by
:func:`run_sweep` with the command that made it beside it (``COMMAND.txt``).
"""

from __future__ import annotations

import csv
import itertools
import json
import logging
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from thrombosim.cfd.options import CfdSetup
from thrombosim.cfd.pipeline import _replace_dir, run_tip_cfd
from thrombosim.errors import ParameterError
from thrombosim.helix import HelixGeometry, SwirlCorrelation

log = logging.getLogger(__name__)

TABLE_NAME = "helix_torque_table.csv"
FIT_NAME = "helix_torque_fit.json"

#: Columns of the calibration table, SI values.
COLUMNS = ("rib_height_m", "pitch_m", "flow_rate_m3s", "inner_diameter_m", "rib_width_m",
           "starts", "rib_length_m", "cells", "iterations", "converged", "pressure_drop_Pa",
           "axial_force_N", "torque_Nm", "torque_outlet_Nm", "wall_moment_Nm",
           "torque_per_force_m", "torsion_ratio", "max_flow_rate_error")


@dataclass(frozen=True)
class TorqueFit:
    """A fit of the swirl power law of :class:`thrombosim.helix.SwirlCorrelation`
    (J = a h^b (2 pi R/P)^c Q^d, same a, b, c, d) to a CFD table, with its misfit.

    Attributes
    ----------
    a, b, c, d : float
        As in :class:`~thrombosim.helix.SwirlCorrelation`.
    rms_misfit, max_misfit : float
        RMS and maximum of |J_fit / J - 1| over the table.
    n_points : int
        Rows used.
    """

    a: float
    b: float
    c: float
    d: float
    rms_misfit: float
    max_misfit: float
    n_points: int

    def correlation(self, source: str = "CFD fit") -> SwirlCorrelation:
        """The fitted power law as the helix module's correlation."""
        return SwirlCorrelation(self.a, self.b, self.c, self.d, source)

    def torque(self, rib_height: float, pitch: float, radius: float,
               flow_rate: float) -> float:
        """Correlated torque J [N m] for h [m], P [m], R [m], Q [m^3/s]."""
        return self.correlation().torque(rib_height, pitch, radius, flow_rate)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping with a statement of the units."""
        return {"formula": "J = a * h^b * (2*pi*R/P)^c * Q^d",
                "units": "J [N m], h [m], R and P [m], Q [m^3/s]",
                "a": self.a, "b": self.b, "c": self.c, "d": self.d,
                "rms_misfit": self.rms_misfit, "max_misfit": self.max_misfit,
                "n_points": self.n_points}


def fit_torque_correlation(rows: list[dict[str, Any]]) -> TorqueFit:
    """Least-squares fit of log J on log h, log(2 pi R / P), log Q.

    Rows with J <= 0 or h == 0 are left out. Needs at least four independent rows.
    """
    use = [r for r in rows if float(r["torque_Nm"]) > 0 and float(r["rib_height_m"]) > 0]
    if len(use) < 4:
        raise ParameterError("sweep", len(use), "at least 4 ribbed cases with positive torque")
    h = np.array([float(r["rib_height_m"]) for r in use])
    tan = np.array([2 * math.pi * 0.5 * float(r["inner_diameter_m"]) / float(r["pitch_m"])
                    for r in use])
    q = np.array([float(r["flow_rate_m3s"]) for r in use])
    j = np.array([float(r["torque_Nm"]) for r in use])
    A = np.column_stack([np.ones_like(h), np.log(h), np.log(tan), np.log(q)])
    coef, *_ = np.linalg.lstsq(A, np.log(j), rcond=None)
    fit_j = np.exp(A @ coef)
    rel = fit_j / j - 1
    return TorqueFit(a=float(np.exp(coef[0])), b=float(coef[1]), c=float(coef[2]),
                     d=float(coef[3]), rms_misfit=float(np.sqrt(np.mean(rel**2))),
                     max_misfit=float(np.max(np.abs(rel))), n_points=len(use))


def read_table(path: str | os.PathLike) -> list[dict[str, Any]]:
    """Rows of a calibration table CSV (numbers as floats, ``converged`` as bool)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        d: dict[str, Any] = {}
        for k, v in r.items():
            d[k] = v == "True" if k == "converged" else float(v)
        out.append(d)
    return out


def shipped_table() -> Path:
    """Path of the calibration table shipped in ``thrombosim/data/cfd``."""
    return Path(str(resources.files("thrombosim") / "data" / "cfd" / TABLE_NAME))


def shipped_fit() -> TorqueFit:
    """The correlation fitted to the shipped table (recomputed from it)."""
    return fit_torque_correlation(read_table(shipped_table()))


def sweep_grid(base: HelixGeometry, heights, pitches, flows):
    """``(geometry, flow_rate)`` for every combination (rib width kept from ``base``)."""
    for h, p, q in itertools.product(heights, pitches, flows):
        yield replace(base, rib_height=h, pitch=p), q


def run_sweep(base: HelixGeometry, setup: CfdSetup, heights, pitches, flows,
              output: str | os.PathLike, command: str = "") -> tuple[list[dict], TorqueFit]:
    """Run the grid, write ``helix_torque_table.csv``, ``helix_torque_fit.json`` and
    ``COMMAND.txt`` into ``output`` (replaced atomically once complete).

    Parameters
    ----------
    base : HelixGeometry
        Diameter, rib width, starts and rib length of every case.
    setup : CfdSetup
        Fluid, mesh level and solver control; its flow rate is replaced by ``flows``.
    heights, pitches, flows : sequence of float
        Rib heights [m], pitches [m], flow rates [m^3/s].
    output : path-like
        Output folder.
    command : str
        The command line that made the table, written to ``COMMAND.txt``.
    """
    out = Path(output).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    rows = []
    try:
        for i, (geom, q) in enumerate(sweep_grid(base, heights, pitches, flows)):
            res = run_tip_cfd(geom, replace(setup, flow_rate=q), tmp / "runs" / f"{i:03d}",
                              keep_case=False, figures=False)
            s = res.summary
            rows.append({k: s[k] for k in COLUMNS})
            log.info("sweep %d: h=%.3g mm P=%.3g mm Q=%.3g mL/s -> J=%.4g N m", i,
                     geom.rib_height * 1e3, geom.pitch * 1e3, q * 1e6, s["torque_Nm"])
        shutil.rmtree(tmp / "runs")
        with open(tmp / TABLE_NAME, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v)
                            for k, v in r.items()})
        fit = fit_torque_correlation(read_table(tmp / TABLE_NAME))
        with open(tmp / FIT_NAME, "w") as f:
            json.dump({**fit.as_dict(), "resolution": setup.resolution,
                       "cells_around": setup.circumferential_cells}, f, indent=2)
        (tmp / "COMMAND.txt").write_text(
            "# produced by (from the repository root):\n" + (command or "(python API)") + "\n")
        _replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return rows, fit
