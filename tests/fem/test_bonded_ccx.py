"""CalculiX runs of the bonded stage: analytic small-load checks and the chain model.

Analytic reference: a bar of free length L_free under an axial force
F stretches F L_free / (E A) at small load, with E = 6 (C10 + C01) for a Mooney-Rivlin
solid in the incompressible limit (here nu = 0.49, for which the small-strain modulus
2 mu (1 + nu) is 0.7 % lower).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import brentq

from thrombosim.fem.options import FemSetup
from thrombosim.fem.pipeline import run_fem

pytestmark = pytest.mark.fem  # skipped without ccx, gmsh or meshio (conftest)

C10, C01 = 4.0e3, 2.5e3


def _analytic(model) -> float:
    e = 6.0 * (C10 + C01)
    area = math.pi * model.geometry.clot_diameter ** 2 / 4
    return model.force * model.free_length / (e * area)


def test_roller_small_load_matches_bar_formula(mr_model):
    # distal face on rollers: pure uniaxial tension of the whole 10 mm
    model = replace(mr_model, hold="roller")
    res = run_fem(None, FemSetup(mesh="coarse", threads=2, timeout=120.0), model=model)
    expected = _analytic(model)
    # finite-strain check: incompressible Mooney-Rivlin uniaxial P = 2 (l - l^-2)(C10 + C01/l)
    # solved for the stretch l, corrected to nu = 0.49 by the small-strain modulus ratio
    # 2 mu (1 + nu) / (6 (C10 + C01)) = 1.49 / 1.5
    stress = model.force / (math.pi * 1.5e-3 ** 2)
    lam = brentq(lambda x: 2 * (x - x ** -2) * (C10 + C01 / x) - stress, 1.0, 2.0)
    finite = (lam - 1) * model.free_length * 1.5 / 1.49
    # measured (coarse curved mesh): +0.6 % vs finite, +1.8 % vs F L / (E A)
    assert res.history.elongation[-1] == pytest.approx(finite, rel=0.01)
    assert res.history.elongation[-1] == pytest.approx(expected, rel=0.025)
    assert res.history.reaction[-1] == pytest.approx(model.force, rel=1e-6)
    # stress F / A in the body of the clot (element means, away from the ends)
    assert res.summary["mid_free_axial_stress_kPa"] * 1e3 == pytest.approx(
        model.force / (math.pi * 1.5e-3 ** 2), rel=0.03)


def test_bonded_small_load_matches_free_length_formula(mr_model):
    # lateral surface of the distal 6 mm tied: L_free = 4 mm, plus edge effects
    res = run_fem(None, FemSetup(mesh="coarse", threads=2, timeout=120.0), model=mr_model)
    expected = _analytic(mr_model)
    elong = res.history.elongation
    # linear in the load at small load
    assert elong[-1] / elong[0] == pytest.approx(res.history.load_factor[-1]
                                                 / res.history.load_factor[0], rel=1e-2)
    # the tied edge locks lateral contraction (stiffer) while the held core still
    # stretches: measured -4.6 % at 1, 0.5 and 0.35 mm meshes (converged), so 7 %
    assert elong[-1] == pytest.approx(expected, rel=0.07)
    assert elong[-1] < expected


def test_torque_twist_matches_saint_venant(mr_model):
    # clamped distal face, torque only: twist T L / (G J) with G = mu = 2 (C10 + C01)
    r, length = 1.5e-3, mr_model.geometry.clot_length
    polar = math.pi * r ** 4 / 2
    tau = 100.0  # surface shear stress [Pa]: shear strain 0.8 %
    model = replace(mr_model, hold="distal-face", force=0.0, torque=tau * polar / r)
    res = run_fem(None, FemSetup(mesh="coarse", threads=2, timeout=120.0), model=model)
    mesh, u = res.mesh, res.history.nodal_displacement[-1]
    face = mesh.node_sets["proximal_face"]
    x = mesh.nodes[face]
    rim = np.hypot(x[:, 1], x[:, 2]) > 0.9 * r
    # small rotation of the rim about x: u_theta / r with e_theta = (0, -z, y) / r
    u_theta = (-x[rim, 2] * u[face][rim, 1] + x[rim, 1] * u[face][rim, 2]) / r
    twist = float(np.mean(u_theta / r))
    expected = model.torque * length / (2 * (C10 + C01) * polar)
    # measured on the coarse mesh: +1.0 %
    assert twist == pytest.approx(expected, rel=0.03), f"twist {twist:.5g} vs {expected:.5g}"
