"""The suction circuit coupled both ways with the clot chain (suction.profile = circuit)."""

import math

import numpy as np
import pytest

import thrombosim
from thrombosim.model.loads import circuit_of
from thrombosim.suction import simulate_circuit


@pytest.fixture(scope="module")
def coupled():
    # output every 0.05 ms: the slide out takes ~3 ms
    return thrombosim.simulate(thrombosim.load_case("mca-pump-068-coupled",
                                                    {"solver.time_step": "0.05 ms",
                                                     "solver.duration": "2.2 s"}))


def test_coupled_run_conserves_volume(coupled):
    f, c = coupled.fields, coupled.output.circuit
    assert coupled.output.status == "extracted"
    # sealed tip: all that enters the catheter is swept in by the clot face
    assert np.allclose(f["aspirated_volume"], f["clot_volume"], rtol=1e-9, atol=1e-15)
    area = circuit_of(coupled.case).face_area
    swept = area * coupled.output.u[:, 0]
    assert f["clot_volume"][-1] == pytest.approx(swept[-1], rel=0.01)
    # what reached the pump = what entered + what the line walls gave up
    circuit = circuit_of(coupled.case)
    stored = circuit.stored_volume(c["final_state"]) - circuit.stored_volume(c["initial_state"])
    balance = f["aspirated_volume"][-1] + stored - f["source_volume"][-1]
    assert abs(balance) < 1e-9 * f["source_volume"][-1]


def test_held_clot_sees_the_stand_alone_circuit_pressure():
    """A bonded clot barely moves: the coupled face suction is the circuit's own response."""
    case = thrombosim.load_case("mca-pump-068-coupled", {
        "contact.model": "bonded", "contact.length": "6 mm", "solver.duration": "1 s",
        "contact.friction_static": None, "contact.friction_kinetic": None,
        "clot.material.youngs_modulus": "100 MPa"})  # stiff: the face does not move
    r = thrombosim.simulate(case)
    alone = simulate_circuit(circuit_of(case), r.output.time, clot_flow=None, contact_time=0.0)
    s = r.fields["suction_pressure"]
    assert np.allclose(s, alone.face_suction, rtol=0.01, atol=0.002 * s.max())


def test_piston_effect_lowers_the_face_suction(coupled):
    """Once the clot slides it draws volume like a piston: its face sees less suction than
    the same circuit corked by a clot at rest (the stand-alone response)."""
    t = coupled.output.time
    alone = simulate_circuit(circuit_of(coupled.case), t, clot_flow=None, contact_time=0.0)
    onset = coupled.summary["slip_onset_time_s"]
    sliding = t >= onset
    assert sliding.sum() > 10
    s = coupled.fields["suction_pressure"]
    # before the slide the clot only stretches (and slips in short bursts at the proximal
    # edge of the contact, which dip the suction by up to 10 %): median within 1 %
    before = (t > 0.1) & (t < 0.9 * onset)
    assert np.median(np.abs(s[before] / alone.face_suction[before] - 1)) < 0.01
    assert s[sliding].mean() < alone.face_suction[sliding].mean()


def test_circuit_profile_needs_explicit_solver_and_a_circuit():
    with pytest.raises(thrombosim.ParameterError, match="solver.method"):
        thrombosim.load_case("mca-pump-068-coupled", {"solver.method": "newmark"})
    with pytest.raises(thrombosim.ParameterError, match="circuit"):
        thrombosim.load_case("mca-pump-068", {"suction.profile": "circuit"})
    with pytest.raises(thrombosim.ParameterError, match="circuit.source"):
        thrombosim.load_case("mca-pump-068-coupled", {"circuit.source": "vacuum-cleaner"})


def test_helix_preset_sets_the_torsion_ratio():
    from thrombosim.helix import helix_preset, torsion_ratio

    case = thrombosim.load_case("paper-10mm", {"suction.helix": "helix-4"})
    r = thrombosim.simulate(case)
    expected = torsion_ratio(helix_preset("helix-4"), radius=1.5e-3)
    assert r.model.torsion_ratio == pytest.approx(expected)
    assert r.summary["peak_torque_N_mm"] == pytest.approx(
        expected * r.summary["peak_suction_force_N"] * 1.5, rel=1e-9)
    with pytest.raises(thrombosim.ParameterError, match="suction.torsion_ratio"):
        thrombosim.load_case("paper-10mm", {"suction.helix": "helix-4",
                                            "suction.torsion_ratio": 0.2})
    assert math.isfinite(r.summary["max_von_mises_stress_kPa"])


def test_coupled_case_through_the_cli(tmp_path, capsys):
    import json

    import xarray as xr

    from thrombosim.cli import main

    out = tmp_path / "o"
    assert main(["run", "--preset", "mca-pump-068-coupled", "--set", "solver.duration=0.5 s",
                 "-o", str(out), "--no-figures"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["aspirated_volume_mL"] >= 0 and "time_to_90pct_vacuum_s" in s
    ds = xr.open_dataset(out / "results.nc", engine="h5netcdf")
    assert ds["tip_flow"].attrs["units"] == "m3/s"
    ds.close()
    assert main(["run", str(out / "case.toml"), "-o", str(tmp_path / "again"),
                 "--no-figures"]) == 0
    assert json.loads((tmp_path / "again" / "summary.json").read_text()) == s
    assert main(["show", "--preset", "mca-pump-068-coupled"]) == 0
    assert "circuit: resistance" in capsys.readouterr().out


def test_case_holds_the_validated_circuit_and_writes_it_back():
    from thrombosim.case.casefile import case_from_dict
    from thrombosim.suction import Circuit

    case = thrombosim.load_case("mca-pump-068-coupled")
    assert isinstance(case.circuit, Circuit)
    assert circuit_of(case) is case.circuit
    data = case.to_dict()
    assert isinstance(data["circuit"]["source"]["pressure"], str)  # user units
    again = case_from_dict(data).circuit
    assert again.face_area == pytest.approx(case.circuit.face_area, rel=1e-12)
    assert again.source.suction == pytest.approx(case.circuit.source.suction, rel=1e-11)
    assert [line.name for line in again.lines] == [line.name for line in case.circuit.lines]
    assert again.total_resistance() == pytest.approx(case.circuit.total_resistance(),
                                                     rel=1e-11)
    for key, value in (("circuit.tip.closing_time", "-1 s"),
                       ("circuit.lines", "[]"),
                       ("circuit.blood.viscosity", "0 mPa*s")):
        with pytest.raises(thrombosim.ParameterError, match=key.replace(".", r"\.")):
            thrombosim.load_case("mca-pump-068-coupled", {key: value})
