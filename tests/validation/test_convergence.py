"""Convergence in the number of slices N."""

import math

import numpy as np
import pytest
from casebuilder import make_case

from thrombosim import simulate

E, D, L = 100e6, 3e-3, 10e-3  # stiff: displacements << slice length (no slide-out effect)
A = math.pi * D**2 / 4


def _partial_slip(n):
    """Friction q over the distal 6.3 mm, load F = R / 2 ramped slowly (quasi-static)."""
    lc, resistive, load_p = 6.3e-3, 0.02, 0.5 * 0.02 / A
    over = {"clot.slices": n, "clot.material.youngs_modulus": f"{E} Pa",
            "contact.model": "resistive-force", "contact.length": "6.3 mm",
            "contact.resistive_force": f"{resistive} N", "suction.pressure": f"{load_p} Pa",
            "suction.profile": "ramp", "suction.rise_time": "1 s", "solver.duration": "1 s",
            "solver.time_step": "20 ms"}
    r = simulate(make_case(over))
    force = load_p * A
    slip = force / (resistive / lc)  # length over which the friction is at capacity
    exact = force / (E * A) * ((L - lc) + slip / 2)
    return r.fields["clot_elongation"][-1], exact


def test_material_law_converges_in_n_to_the_continuum():
    """Partial slip under uniform friction: e = F/(EA) (L_free + s/2), s = F / q.

    Small-displacement analytic solution; the clot is made stiff so that the material
    sliding out of the contact zone (which the model follows, ~0.4 % at 100 kPa) is
    negligible.
    """
    ns = [5, 10, 20, 40, 80, 160]
    errs = []
    for n in ns:
        e, exact = _partial_slip(n)
        errs.append(abs(e - exact) / exact)
    rates = [math.log2(a / b) for a, b in zip(errs, errs[1:], strict=False)]
    # measured rates 3.19, 1.94, 1.29, 1.85, 2.61 (median 1.94; the contact edge cutting a
    # slice makes them uneven) and 9.9e-6 at N = 160: asserted with a margin below those
    assert np.median(rates) > 1.5
    assert min(rates) > 1.1
    assert errs[-1] < 2e-5


def test_paper_spring_does_not_converge():
    """The paper's per-spring K: the total stiffness is K / N, elongation grows with N."""
    mat = {"model": "paper-spring", "stiffness": "0.45 N/mm"}
    e = [simulate(make_case({"clot.slices": n, "clot.material": mat})).fields[
        "clot_elongation"][-1] for n in (6, 12, 24)]
    assert e[1] / e[0] == pytest.approx(2.0, rel=1e-9)
    assert e[2] / e[1] == pytest.approx(2.0, rel=1e-9)
    r = simulate(make_case({"clot.material": mat}))
    assert any("does not converge" in w or "no convergence" in w for w in r.warnings)
