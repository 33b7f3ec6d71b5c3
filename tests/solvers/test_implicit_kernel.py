"""The implicit kernels' counters: Newton iterations and step cuts of newmark and quasi-static."""

from __future__ import annotations

import re

import pytest
from casebuilder import make_case

import thrombosim
from thrombosim import simulate
from thrombosim.cli import main
from thrombosim.errors import SolverError

IMPLICIT = ("newmark", "quasi-static")
RAMP = {"suction.profile": "ramp", "suction.rise_time": "10 ms", "contact.length": "3 mm"}
MOONEY_RIVLIN = {"clot.material.model": "mooney-rivlin", "clot.material.c10": "20 kPa",
                 "clot.material.c01": "5 kPa", "clot.material.youngs_modulus": None,
                 "suction.pressure": "60 kPa"}
# a table that stiffens 100-fold at 5 % strain: Newton overshoots the kink on a large step
STEEP_TABLE = {"clot.material.model": "table", "clot.material.youngs_modulus": None,
               "clot.material.strain": [0, 0.05, 0.1, 2.0],
               "clot.material.stress": [0, 1, 100, 120], "clot.material.stress_unit": "kPa",
               "contact.length": "2 mm", "suction.profile": "ramp",
               "suction.rise_time": "40 ms", "suction.pressure": "80 kPa",
               "solver.duration": "200 ms"}


def _run(method: str, overrides: dict):
    return simulate(make_case({**overrides, "solver.method": method})).output


def _rows(out) -> int:
    return out.u.shape[0] - 1


def _smooth_cases(method: str):
    yield _run(method, RAMP)
    yield _run(method, {**RAMP, **MOONEY_RIVLIN})
    yield simulate(thrombosim.load_case("paper-10mm", {"solver.method": method,
                                                       "suction.helix": "helix-4",
                                                       "solver.duration": "0.5 s"})).output


@pytest.mark.parametrize("method", IMPLICIT)
def test_newton_iterations_are_between_one_and_the_cap_per_step(method):
    for out in _smooth_cases(method):
        assert out.steps_taken >= 1
        assert out.steps_taken <= out.newton_iterations <= 40 * out.steps_taken


@pytest.mark.parametrize("method", IMPLICIT)
def test_linear_problem_converges_in_one_newton_solve_per_step(method):
    """Linear springs, bonded: the residual is linear in the positions, so one Newton solve
    reaches equilibrium and the next evaluation confirms it (1 iteration when the predictor
    already balances, 2 otherwise)."""
    out = _run(method, RAMP)
    assert out.steps_taken == _rows(out) == 10
    assert out.steps_taken <= out.newton_iterations <= 2 * out.steps_taken


@pytest.mark.parametrize("method", IMPLICIT)
def test_mooney_rivlin_needs_more_newton_iterations_than_a_linear_law(method):
    linear = _run(method, RAMP)
    nonlinear = _run(method, {**RAMP, **MOONEY_RIVLIN})
    assert nonlinear.steps_taken == linear.steps_taken
    assert nonlinear.newton_iterations > 2 * nonlinear.steps_taken
    assert nonlinear.newton_iterations > linear.newton_iterations


@pytest.mark.parametrize("method", IMPLICIT)
def test_smooth_cases_take_no_step_cut(method):
    """Without a cut every step is one output step (the implicit methods never sub-step)."""
    for out in _smooth_cases(method):
        assert out.step_cuts == 0
        assert out.steps_taken == _rows(out)
        assert not any("retried with half the step" in note for note in out.notes)


def test_sliding_press_fit_takes_no_step_cut():
    case = thrombosim.load_case("paper-10mm-slip", {"solver.method": "newmark",
                                                    "solver.duration": "1 s"})
    out = simulate(case).output
    assert out.status == "extracted"
    assert out.step_cuts == 0 and out.steps_taken == _rows(out)
    assert out.steps_taken <= out.newton_iterations <= 40 * out.steps_taken


@pytest.mark.parametrize("method, step", [("newmark", "20 ms"), ("quasi-static", "50 ms")])
def test_step_cuts_are_counted_where_newton_fails(method, step):
    """Each cut halves the step for the rest of its output interval, at most 8 times per
    interval: rows < steps <= rows 2^8 and 1 <= cuts <= 8 rows (steps - rows, which counts
    every extra sub-step, is more than 8 rows here)."""
    out = _run(method, {**STEEP_TABLE, "solver.time_step": step})
    rows = _rows(out)
    assert out.status == "completed"
    assert rows < out.steps_taken <= rows * 2**8
    assert 1 <= out.step_cuts <= 8 * rows < out.steps_taken - rows
    assert out.newton_iterations <= 40 * (out.steps_taken + out.step_cuts)
    assert any(f"on {out.step_cuts} step(s)" in note for note in out.notes)


def test_cli_reports_the_step_cuts(tmp_path, capsys):
    case = make_case({**STEEP_TABLE, "solver.method": "newmark", "solver.time_step": "5 ms"})
    path = tmp_path / "steep.toml"
    path.write_text(case.to_toml())
    before = path.read_bytes()
    assert main(["run", str(path)]) == 0
    captured = capsys.readouterr()
    match = re.search(r"note: newmark: Newton did not converge on (\d+) step\(s\)",
                      captured.out)
    assert match and int(match.group(1)) >= 1
    assert "Traceback" not in captured.err
    assert path.read_bytes() == before


def test_newton_failure_is_a_solver_error_with_exit_code_3(tmp_path, capsys):
    overrides = {**STEEP_TABLE, "solver.method": "newmark", "solver.time_step": "50 ms"}
    with pytest.raises(SolverError, match="1/256 of solver.time_step"):
        simulate(make_case(overrides))
    path = tmp_path / "steep.toml"
    path.write_text(make_case(overrides).to_toml())
    before = path.read_bytes()
    out_dir = tmp_path / "results"
    assert main(["run", str(path), "-o", str(out_dir)]) == 3
    captured = capsys.readouterr()
    assert "Newton did not converge" in captured.err and "Traceback" not in captured.err
    assert not out_dir.exists()
    assert path.read_bytes() == before
