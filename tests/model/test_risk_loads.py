"""Fragmentation criterion, suction profiles and initial velocity."""

import math

import numpy as np
import pytest
from casebuilder import make_case

from thrombosim import load_case, simulate
from thrombosim.model.risk import assess_fragmentation


def test_fragmentation_at_the_stress_limit():
    base = simulate(load_case("paper-10mm")).summary
    assert not base["fragmentation"]
    assert base["safety_factor"] == pytest.approx(400 / base["max_von_mises_stress_kPa"])
    low = simulate(load_case("paper-10mm", {"failure.stress_limit": "0.02 MPa"}))
    s = low.summary
    assert s["fragmentation"] and s["safety_factor"] < 1
    vm = low.fields["von_mises_stress"]
    first = np.argmax((vm >= 2e4).any(axis=1))
    assert s["fragmentation_time_s"] == pytest.approx(low.output.time[first])
    assert vm[first, s["fragmentation_slice"] - 1] >= 2e4


def test_strain_limit_and_first_exceedance():
    t = np.array([0.0, 1.0, 2.0])
    vm = np.array([[0, 0], [1, 5], [9, 9]], dtype=float)
    strain = np.array([[0, 0], [0.3, 0.1], [0.5, 0.5]])
    a = assess_fragmentation(t, vm, strain, stress_limit=4.0)
    assert (a.fragmentation, a.time, a.slice_index, a.criterion) == (True, 1.0, 1, "stress")
    b = assess_fragmentation(t, vm, strain, stress_limit=100.0, strain_limit=0.25)
    assert (b.fragmentation, b.time, b.slice_index, b.criterion) == (True, 1.0, 0, "strain")
    assert b.safety_factor == pytest.approx(100 / 9)


def test_high_stress_is_flagged():
    # 90 kPa over a 4 mm lumen pulling a 3 mm clot: 160 kPa in the clot
    r = simulate(make_case({"suction.pressure": "90 kPa", "suction.loaded_area":
                            "catheter-lumen", "suction.catheter_inner_diameter": "4 mm",
                            "clot.material.youngs_modulus": "1 MPa"}))
    assert r.summary["max_von_mises_stress_kPa"] == pytest.approx(160, rel=1e-6)
    assert any("real clots break" in w for w in r.warnings)


def test_table_profile_drives_the_load(tmp_path):
    csv = tmp_path / "p.csv"
    csv.write_text("# gauge pressure\ntime,pressure\n0,0\n0.004,-20\n0.01,-20\n")
    case = make_case({"suction.profile": "table", "suction.table": str(csv),
                      "suction.table_pressure_unit": "kPa"})
    r = simulate(case)
    area = math.pi * (3e-3) ** 2 / 4
    expected = np.interp(r.output.time, [0, 0.004, 0.01], [0, 20e3, 20e3]) * area
    assert np.allclose(r.fields["load_force"], expected, rtol=1e-12)
    csv.write_text("time,pressure\n0,-5\n0.01,5\n")
    with pytest.raises(Exception, match="one sign"):
        simulate(make_case({"suction.profile": "table", "suction.table": str(csv)}))


@pytest.mark.parametrize("method", ["explicit", "newmark"])
def test_initial_velocity_energy(method):
    """Unloaded clamped chain launched at v0: its energy stays that of the initial motion."""
    case = make_case({"suction.pressure": "0 kPa", "clot.initial_velocity": "0.01 m/s",
                      "solver.method": method, "solver.alpha": 0.0,
                      "solver.time_step": "0.01 ms", "solver.substep": True})
    r = simulate(case)
    m = r.model.face_mass[:-1]  # the clamped distal face does not move
    e0 = 0.5 * np.sum(m) * 0.01**2
    total = r.fields["kinetic_energy"] + r.fields["strain_energy"]
    assert np.allclose(total, e0, rtol=0.05 if method == "explicit" else 1e-6)
