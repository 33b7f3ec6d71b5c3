"""Tip CFD pieces that need no OpenFOAM: setup, mesh cuts, inlet profile, monitors, fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from thrombosim.cfd.case import poiseuille_inlet
from thrombosim.cfd.mesh import angular_intervals
from thrombosim.cfd.options import CfdSetup
from thrombosim.cfd.runner import read_dat, torque_converged
from thrombosim.cfd.sweep import (
    FIT_NAME,
    TorqueFit,
    fit_torque_correlation,
    read_table,
    shipped_table,
)
from thrombosim.errors import ParameterError
from thrombosim.helix import HelixGeometry


def test_setup_from_user_quantities():
    s = CfdSetup.from_mapping({"flow_rate": "2 mL/s", "density": "1060 kg/m^3",
                               "viscosity": "3.5 mPa*s"})
    assert s.flow_rate == pytest.approx(2e-6)
    assert s.kinematic_viscosity == pytest.approx(3.5e-3 / 1060)
    # Re = 4 rho Q / (pi mu D) ~ 386 for the 2 mm tip: laminar
    assert s.reynolds_number(2e-3) == pytest.approx(385.6, rel=1e-3)
    with pytest.raises(ParameterError, match="cfd.flow_rate"):
        CfdSetup.from_mapping({"flow_rate": "2 mm"})


def test_rib_sectors_cover_axial_width():
    g = HelixGeometry(rib_height=0.3e-3, pitch=5e-3, rib_width=0.3e-3, starts=3)
    iv = angular_intervals(g)
    rib = sum(b - a for a, b, r in iv if r)
    # each start's rib occupies 2 pi w / P of the turn in a cross-section
    assert rib == pytest.approx(3 * 2 * math.pi * 0.3 / 5)
    assert sum(b - a for a, b, _ in iv) == pytest.approx(2 * math.pi)
    assert max(b - a for a, b, _ in iv) <= math.pi / 2 + 1e-12


def test_poiseuille_inlet_flux_is_exact():
    rng = np.random.default_rng(0)
    r = np.sqrt(rng.uniform(0, 1, 400)) * 1e-3
    t = rng.uniform(0, 2 * math.pi, 400)
    centres = np.column_stack([r * np.cos(t), r * np.sin(t), np.zeros_like(r)])
    areas = np.zeros_like(centres)
    areas[:, 2] = -math.pi * 1e-6 / 400          # outward normal of the inlet is -z
    u = poiseuille_inlet(centres, areas, 1e-3, 2e-6)
    assert -(u[:, 2] * areas[:, 2]).sum() == pytest.approx(2e-6, rel=1e-12)
    assert np.all(u[:, :2] == 0)


def test_read_dat_skips_comments_and_partial_lines(tmp_path):
    p = tmp_path / "moment.dat"
    p.write_text("# Moment\n# Time (total_x total_y total_z)\n1 (1 2 3)\n2 (4 5 6)\n3 (7 8")
    d = read_dat(p)
    assert d.shape == (2, 4)
    assert d[-1, 3] == 6


def test_torque_criterion():
    it = np.arange(1, 201, dtype=float)
    settled = {"iteration": it, "moment_z": 1e-7 * (1 + np.exp(-it / 5)),
               "force_z": 1e-3 * np.ones_like(it), "p_inlet": 0.5 * np.ones_like(it)}
    assert torque_converged(settled, 50, 1e-4, 1e-9)
    drifting = dict(settled, moment_z=1e-7 * (1 + 1e-3 * it))
    assert not torque_converged(drifting, 50, 1e-4, 1e-9)
    # a bounded oscillation of 0.4 % around a settled mean converges on the averages
    wobbly = dict(settled, moment_z=1e-7 * (1 + 2e-3 * np.sin(it)))
    assert torque_converged(wobbly, 50, 1e-3, 1e-9)
    assert not torque_converged(wobbly, 50, 1e-3, 1e-9, oscillation=1e-3)


def test_fit_recovers_power_law():
    rows = []
    for h in (0.1e-3, 0.2e-3, 0.3e-3):
        for p in (3e-3, 5e-3):
            for q in (1e-6, 2e-6):
                j = 2.0 * h**1.5 * (2 * math.pi * 1e-3 / p) ** 0.7 * q**1.9
                rows.append({"rib_height_m": h, "pitch_m": p, "flow_rate_m3s": q,
                             "inner_diameter_m": 2e-3, "torque_Nm": j})
    fit = fit_torque_correlation(rows)
    assert (fit.b, fit.c, fit.d) == pytest.approx((1.5, 0.7, 1.9), abs=1e-9)
    assert fit.rms_misfit < 1e-9


def test_correlation_reproduces_shipped_table():
    """The shipped fit reproduces every row of the shipped table within its stated misfit."""
    import json

    path = shipped_table()
    if not path.is_file():
        pytest.skip("calibration table not generated yet")
    rows = read_table(path)
    stored = json.loads((path.parent / FIT_NAME).read_text())
    fit = fit_torque_correlation(rows)
    for k in ("a", "b", "c", "d"):
        assert fit.as_dict()[k] == pytest.approx(stored[k], rel=1e-6)
    assert isinstance(fit, TorqueFit)
    for r in rows:
        j = fit.torque(r["rib_height_m"], r["pitch_m"], 0.5 * r["inner_diameter_m"],
                       r["flow_rate_m3s"])
        assert abs(j / r["torque_Nm"] - 1) <= stored["max_misfit"] * (1 + 1e-6)
    assert fit.rms_misfit == pytest.approx(stored["rms_misfit"], rel=1e-6)
    assert (path.parent / "COMMAND.txt").read_text().count("thrombosim cfd-sweep") == 1


def test_cli_parses_user_quantities():
    import argparse

    from thrombosim.cfd.cli import _geometry, _setup, add_cfd_parser, add_cfd_sweep_parser

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    add_cfd_parser(sub)
    add_cfd_sweep_parser(sub)
    args = parser.parse_args(["cfd", "--rib-height", "0.2 mm", "--pitch", "4 mm",
                              "--flow", "1.5 mL/s", "--resolution", "medium", "-o", "x"])
    g, s = _geometry(args), _setup(args)
    assert (g.rib_height, g.pitch) == pytest.approx((0.2e-3, 4e-3))
    assert s.flow_rate == pytest.approx(1.5e-6)
    assert s.resolution == "medium"
    assert args.handler.__name__ == "cmd_cfd"
    args = parser.parse_args(["cfd-sweep", "--heights", "0.1 mm", "--pitches", "3 mm",
                              "--flows", "1 mL/s", "2 mL/s", "-o", "y"])
    assert args.handler.__name__ == "cmd_cfd_sweep"
    with pytest.raises(ParameterError, match="helix.rib_height"):
        _geometry(parser.parse_args(["cfd", "--rib-height", "2 s", "-o", "x"]))
