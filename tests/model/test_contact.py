import math

import pytest

from thrombosim.model.contact import press_fit_pressure, resistive_force


def test_lame_press_fit_against_hand_computation():
    # the paper's Table 2, corrected: delta 0.04 mm (diametral), E_i 0.06 MPa,
    # E_o 0.11 MPa, d 3, d_o 5 mm
    d, do, delta = 3e-3, 5e-3, 0.04e-3
    outer = (d / 0.11e6) * ((do**2 + d**2) / (do**2 - d**2) + 0.45)  # 2.125 + 0.45
    inner = (d / 0.06e6) * (1 - 0.49)
    hand = delta / (outer + inner)
    p = press_fit_pressure(delta, d, do, 0.11e6, 0.45, 0.06e6, 0.49)
    assert p == pytest.approx(hand, rel=1e-12)
    assert p == pytest.approx(420.0, rel=0.01)  # ~0.42 kPa
    f = resistive_force(p, d, 0.4, 6e-3)
    assert f == pytest.approx(0.0095, rel=0.01)  # the paper's ~0.01 N reference
    assert f == pytest.approx(0.4 * p * math.pi * d * 6e-3)


def test_radial_convention_doubles_pressure():
    args = (0.04e-3, 3e-3, 5e-3, 0.11e6, 0.45, 0.06e6, 0.49)
    assert press_fit_pressure(*args, convention="radial") == pytest.approx(
        2 * press_fit_pressure(*args))


def test_rigid_artery_limit():
    # E_o -> inf: p = delta / ((d / E_i) (1 - nu_i)), the solid cylinder squeezed alone
    p = press_fit_pressure(1e-5, 3e-3, 5e-3, 1e15, 0.45, 1e5, 0.3)
    assert p == pytest.approx(1e-5 / (3e-3 / 1e5 * 0.7), rel=1e-8)
