"""Every preset and every example runs (PyBaMM-style: examples are tests)."""

import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import thrombosim
from thrombosim.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("name", thrombosim.preset_names())
def test_every_preset_runs(name):
    case = thrombosim.load_case(name)
    result = thrombosim.simulate(case)
    s = result.summary
    assert s["max_von_mises_stress_kPa"] > 0
    assert np.all(np.isfinite(result.fields["von_mises_stress"]))
    assert case.description  # each preset documents its source and assumptions


def test_paper_presets_reproduce_the_paper_elongation():
    """Paper Results: total elongation of the 10 mm clot 2.8 mm at 30 kPa (Fig. 11)."""
    s = thrombosim.simulate(thrombosim.load_case("paper-10mm")).summary
    assert s["final_elongation_mm"] == pytest.approx(2.8, abs=0.05)
    assert not s["extracted"]
    slip = thrombosim.simulate(thrombosim.load_case("paper-10mm-slip")).summary
    assert slip["extracted"]
    assert slip["resistive_force_N"] == pytest.approx(0.0095, rel=0.01)
    assert slip["slip_onset_force_N"] == pytest.approx(slip["resistive_force_N"], rel=0.1)


def _is_sweep_spec(path):
    return "[sweep]" in path.read_text()  # sweep specs are run by tests/sweep


@pytest.mark.parametrize("path", sorted(p for p in EXAMPLES.glob("*.toml")
                                        if not _is_sweep_spec(p)), ids=lambda p: p.name)
def test_example_cases_run(path, tmp_path):
    assert main(["run", str(path), "-o", str(tmp_path / "out"), "--no-figures"]) == 0


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.py")), ids=lambda p: p.name)
def test_example_scripts_run(path, tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", [str(path), str(tmp_path / "out")])
    runpy.run_path(str(path), run_name="__main__")


def test_readme_commands_are_in_ci():
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    ci = (root / ".ci" / "run").read_text()
    assert "thrombosim run --preset paper-10mm" in readme
    test_cmd = [line.strip() for line in readme.splitlines() if "python -m pytest" in line]
    assert test_cmd and any(cmd.split("&&")[-1].strip() in ci for cmd in test_cmd)


def test_subprocess_exit_code_2():
    res = subprocess.run([sys.executable, "-m", "thrombosim.cli", "run", "--preset",
                          "paper-10mm", "--set", "clot.slices=-3"], capture_output=True,
                         text=True, check=False)
    assert res.returncode == 2
    assert "clot.slices" in res.stderr and "Traceback" not in res.stderr
