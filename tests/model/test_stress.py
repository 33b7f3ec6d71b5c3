import numpy as np
import pytest

from thrombosim.model.stress import (
    mohr_circle,
    reduced_area,
    slice_stresses,
    torsional_shear,
    tresca_shear,
    von_mises,
)

rng = np.random.default_rng(7)


def test_mohr_against_eigenvalues():
    sx, sy, t = rng.normal(size=(3, 200)) * 1e4
    m = mohr_circle(sx, sy, t)
    for j in range(200):
        ev = np.linalg.eigvalsh([[sx[j], t[j]], [t[j], sy[j]]])
        assert m["sigma_1"][j] == pytest.approx(ev[1], rel=1e-12, abs=1e-9)
        assert m["sigma_2"][j] == pytest.approx(ev[0], rel=1e-12, abs=1e-9)
        assert m["tau_max"][j] == pytest.approx(0.5 * (ev[1] - ev[0]), rel=1e-12, abs=1e-9)


def test_von_mises_plane_stress_forms():
    sx, t = rng.normal(size=(2, 100)) * 1e4
    m = mohr_circle(sx, 0 * sx, t)
    assert np.allclose(von_mises(m["sigma_1"], m["sigma_2"]), np.sqrt(sx**2 + 3 * t**2),
                       rtol=1e-12)
    # general: against the 3D deviatoric definition with s3 = 0
    s1, s2 = m["sigma_1"], m["sigma_2"]
    vm3d = np.sqrt(0.5 * ((s1 - s2) ** 2 + s2**2 + s1**2))
    assert np.allclose(von_mises(s1, s2), vm3d, rtol=1e-12)


def test_tresca_is_max_shear_of_3d_state():
    s1, s2 = np.sort(rng.normal(size=(2, 100)) * 1e4, axis=0)[::-1]
    principal = np.stack([s1, s2, 0 * s1])
    expected = 0.5 * (principal.max(axis=0) - principal.min(axis=0))
    assert np.allclose(tresca_shear(s1, s2), expected)


def test_torsional_shear_and_reduced_section():
    assert torsional_shear(1e-6, 3e-3) == pytest.approx(1e-6 * 1.5e-3 / (np.pi * 3e-3**4 / 32))
    a0 = 7e-6
    assert reduced_area(a0, 0.1, 0.5, "poisson") == pytest.approx(a0 * 0.95**2)
    assert reduced_area(a0, 0.1, 0.5, "incompressible") == pytest.approx(a0 / 1.1)
    s = slice_stresses(np.array([0.1]), np.array([0.0]), np.array([0.0]), a0, 3e-3, 0.49)
    assert s["von_mises_stress"][0] == pytest.approx(0.1 / a0)
