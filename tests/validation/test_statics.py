"""Static verification problems: clamped bar, uniform friction, torsion."""

import math

import numpy as np
import pytest
from casebuilder import make_case

from thrombosim import simulate

E, D, L, P = 100e3, 3e-3, 10e-3, 10e3
A = math.pi * D**2 / 4
F = P * A


@pytest.mark.parametrize("n", [1, 3, 10, 40])
def test_clamped_bar_static_elongation_and_stress(n):
    """Elongation F L / (E A) and stress F / A, exact for the lumped chain at any N."""
    r = simulate(make_case({"clot.slices": n}))
    elong = r.fields["clot_elongation"][-1]
    assert elong == pytest.approx(F * L / (E * A), rel=1e-9)
    assert np.allclose(r.fields["axial_stress"][-1], F / A, rtol=1e-9)


def test_clamped_bar_nonlinear_mooney_rivlin():
    """Uniform force: every slice at the stretch solving P(lambda) = F / A0."""
    from scipy.optimize import brentq

    c10, c01 = 4e3, 2.5e3
    r = simulate(make_case({"clot.material": {"model": "mooney-rivlin", "c10": "4 kPa",
                                              "c01": "2.5 kPa"}, "suction.pressure": "8 kPa"}))
    target = 8e3  # nominal stress = F / A0 with the load on the clot face
    lam = brentq(lambda x: 2 * (x - x**-2) * (c10 + c01 / x) - target, 1.0, 10.0)
    assert r.fields["clot_elongation"][-1] == pytest.approx((lam - 1) * L, rel=1e-8)


@pytest.mark.parametrize("method", ["quasi-static", "newmark"])
def test_uniform_friction_at_slip_gives_half_the_clamped_elongation(method):
    """Friction along the whole length at the point of slip: N falls linearly, e = FL/(2EA).

    Small-displacement solution: the clot is made stiff (100 MPa) so that the material
    sliding out of the contact zone, which the model follows, does not reduce the
    capacity before the load reaches it.
    """
    n = 20
    e_stiff = 1000 * E
    resistive = 1.001 * F  # slip is just not reached
    over = {"clot.slices": n, "clot.material.youngs_modulus": f"{e_stiff} Pa",
            "contact.model": "resistive-force", "contact.length": "10 mm",
            "contact.resistive_force": f"{resistive} N", "suction.profile": "ramp",
            "suction.rise_time": "2 s", "solver.duration": "2 s", "solver.time_step": "10 ms",
            "solver.method": method, "clot.damping_ratio": 1.0}
    r = simulate(make_case(over))
    assert r.output.status == "completed"
    elong = r.fields["clot_elongation"][-1]
    assert elong == pytest.approx(F * L / (2 * e_stiff * A), rel=0.01)
    force = r.fields["axial_force"][-1]
    x = (np.arange(n) + 0.5) / n  # slice centres / L
    assert np.allclose(force, F * (1 - x), atol=0.02 * F)


def test_uniform_friction_slides_past_capacity():
    """Quasi-static: the run ends with status 'sliding' when the load passes the capacity."""
    over = {"clot.material.youngs_modulus": f"{1000 * E} Pa",
            "contact.model": "resistive-force", "contact.length": "10 mm",
            "contact.resistive_force": f"{0.9 * F} N", "suction.profile": "ramp",
            "suction.rise_time": "1 s", "solver.duration": "1 s", "solver.time_step": "10 ms"}
    r = simulate(make_case(over))
    assert r.output.status == "sliding"
    t_slip = r.output.time[-1]
    assert t_slip == pytest.approx(0.9, abs=0.011)


@pytest.mark.parametrize("method", ["quasi-static", "newmark", "explicit"])
def test_torsion_twist(method):
    """Twist T L / (G J) of a clamped clot, G = E / (2 (1 + nu))."""
    nu, ratio = 0.3, 2.0
    over = {"clot.poisson_ratio": nu, "suction.torsion_ratio": ratio, "solver.method": method,
            "clot.damping_ratio": 0.7, "solver.duration": "0.5 s", "solver.time_step": "0.1 ms",
            "solver.substep": True}
    r = simulate(make_case(over))
    torque = ratio * F * D / 2
    g = E / (2 * (1 + nu))
    j = math.pi * D**4 / 32
    assert r.fields["clot_twist"][-1] == pytest.approx(torque * L / (g * j), rel=1e-4)
    # surface shear on the section narrowed by Poisson contraction, d (1 - nu eps)
    d_r = D * (1 - nu * F / (E * A))
    tau = r.fields["shear_stress"][-1]
    assert np.allclose(tau, 16 * torque / (math.pi * d_r**3), rtol=1e-4)
