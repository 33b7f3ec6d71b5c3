"""Joint fits of several measured files: a tensile test of a specimen (the material alone)
with an aspiration time series (the whole case), Mooney-Rivlin and Zener constants, the
per-series weighting, and files refused by name."""

from __future__ import annotations

import csv
import json
import logging
import math
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

import thrombosim
from thrombosim.case.casefile import case_from_dict
from thrombosim.cli import main
from thrombosim.fit.core import fit, specimen_case
from thrombosim.fit.data import read_measured

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "joint_fit.py"
KEYS = ["clot.material.c10", "clot.material.c01", "contact.friction_static"]
#: the example's true case and specimen (the example writes the files of the guide's
#: command); the closed form the data are checked against is written here
_TRUTH = runpy.run_path(str(EXAMPLE))
C10, C01, MU = _TRUTH["C10"], _TRUTH["C01"], _TRUTH["MU"]  # [kPa], [kPa], [-]
LENGTH, DIAMETER = _TRUTH["SPECIMEN"]  # tensile specimen [m]
AREA = math.pi * DIAMETER ** 2 / 4
TRUE_CASE = _TRUTH["TRUE_CASE"]


def mr_force(stretch, c10: float, c01: float):
    """Closed-form uniaxial force of an incompressible Mooney-Rivlin bar [N]:
    F = A0 2 (lambda - lambda^-2) (C10 + C01 / lambda), C10 and C01 in [kPa]."""
    return AREA * 2.0 * (stretch - stretch ** -2) * (1e3 * c10 + 1e3 * c01 / stretch)


def mr_elongation(force, c10: float, c01: float):
    """The closed form inverted on a fine stretch grid: elongation [m] at ``force`` [N]."""
    stretch = np.linspace(1.0, 6.0, 50001)
    return (np.interp(force, mr_force(stretch, c10, c01), stretch) - 1.0) * LENGTH


@pytest.fixture(scope="module")
def truth():
    return case_from_dict(TRUE_CASE, name="joint-truth")


@pytest.fixture(scope="module")
def start(truth):
    return thrombosim.with_overrides(truth, {KEYS[0]: f"{1.6 * C10} kPa",
                                             KEYS[1]: f"{0.6 * C01} kPa", KEYS[2]: 1.4 * MU})


@pytest.fixture(scope="module")
def files(truth, tmp_path_factory):
    """(a) a tensile test from the closed form, 60 forces up to 0.6 N (stretch 3.6);
    (b) the clot elongation of a run of the true case every 1 ms until 97 % of the
    instant its distal face starts to slide (the dislodgement itself, a runaway of a few
    ms, is left out). Noise: 1 % of each series' largest value (equal at every point, as
    the fit assumes), fixed random state."""
    folder = tmp_path_factory.mktemp("joint")
    rng = np.random.default_rng(0)
    level = logging.root.manager.disable
    logging.disable(logging.WARNING)  # the ramp's and the stress limit's notes
    try:
        r = thrombosim.simulate(truth)
    finally:
        logging.disable(level)
    slide = r.output.time[np.argmax(r.fields["face_displacement"][:, -1] > 1e-6)]
    assert 0.1 < slide < 0.25  # the clot holds, then dislodges within the run
    t = np.arange(1e-3, 0.97 * slide, 1e-3)
    e = np.interp(t, r.output.time, r.fields["clot_elongation"])
    e = e + 0.01 * e.max() * rng.standard_normal(t.size)
    aspiration = folder / "aspiration.csv"
    aspiration.write_text("time_s,clot_elongation_mm\n" + "".join(
        f"{float(a)!r},{float(b) * 1e3!r}\n" for a, b in zip(t, e, strict=True)))
    force = np.linspace(0.06, 0.6, 60)
    elong = mr_elongation(force, C10, C01)
    elong = elong + 0.01 * elong.max() * rng.standard_normal(force.size)
    tensile = folder / "tensile.csv"
    tensile.write_text("elongation_mm,force_N\n" + "".join(
        f"{float(b) * 1e3!r},{float(a)!r}\n" for a, b in zip(force, elong, strict=True)))
    return aspiration, tensile


def _fit(case, keys, paths):
    return fit(case, keys, [s for p in paths for s in read_measured(p)],
               specimen=(LENGTH, DIAMETER))


def test_joint_fit_recovers_mooney_rivlin_constants_and_friction(start, files):
    """A tensile test and an aspiration series fitted together, from a start off by
    1.6 / 0.6 / 1.4: each constant within 3 % and within its 95 % interval, no warning.
    The tensile run is the specimen alone (the friction cannot act on it) and the
    aspiration run the whole case; their weighted residuals are joined."""
    res = _fit(start, KEYS, files)
    assert res.converged and not res.warnings, res.warnings
    assert [b["specimen"] for b in res.blocks] == [False, True]
    # no --sigma: each series divided by the root mean square of its measured values
    # times sqrt(n_k / n_mean), recomputed here from the files [m]
    data = [_column(files[0], 1) * 1e-3, _column(files[1], 0) * 1e-3]
    n = np.array([d.size for d in data])
    for b, d, k in zip(res.blocks, data, n, strict=True):
        assert b["weight"] == pytest.approx(math.sqrt(np.mean(d ** 2) * k / n.mean()),
                                            rel=1e-9)
    for j, true in enumerate((C10, C01, MU)):
        assert res.values[j] == pytest.approx(true, rel=0.03), KEYS[j]
        assert res.ci_low[j] < true < res.ci_high[j], KEYS[j]


def test_aspiration_alone_determines_the_sum_not_the_split(start, files):
    """Why the joint fit is needed. The aspiration strains the clot to about 20 %, where
    the Mooney-Rivlin law is nearly linear with the small-strain modulus 6 (C10 + C01):
    alone, it determines C10 + C01 (and the friction, through the slip of the contact)
    but not C10 and C01 one by one (r < -0.99, the correlation warning, wide intervals).
    Uniaxial tension alone separates them only through the curvature of the law at large
    stretch, also with |r| > 0.95. Together the aspiration pins the sum and the tension the
    split: |r| falls below the warning limit and each standard error shrinks."""
    alone = _fit(start, KEYS, files[:1])
    joint = _fit(start, KEYS, files)
    r = alone.correlation[0, 1]
    assert r < -0.99
    assert any("clot.material.c10 and clot.material.c01 are strongly correlated" in w
               for w in alone.warnings)
    cov = np.outer(alone.std_error, alone.std_error) * alone.correlation
    sum_se = math.sqrt(cov[0, 0] + cov[1, 1] + 2 * cov[0, 1])
    assert sum_se / (alone.values[0] + alone.values[1]) < 0.02  # the sum is determined
    assert alone.std_error[1] / alone.values[1] > 0.08  # C01 alone is not
    assert alone.values[0] + alone.values[1] == pytest.approx(C10 + C01, rel=0.02)
    assert abs(joint.correlation[0, 1]) < 0.95
    assert np.all(joint.std_error[:2] < alone.std_error[:2] / 3)


def test_tension_alone_correlation_is_that_of_the_closed_form(truth, files):
    """The correlation of C10 and C01 from the tensile file alone equals the one of the
    closed-form law's Jacobian at the same forces (one series: r depends on J only);
    uniaxial tension of a Mooney-Rivlin solid separates C10 from C01 poorly (Destrade,
    Saccomandi & Sgura 2017, Proc. R. Soc. A 473:20160811)."""
    res = _fit(truth, KEYS[:2], files[1:])
    force = read_measured(files[1])[0].force
    h = 1e-4
    jac = np.column_stack([
        (mr_elongation(force, C10 * (1 + h), C01) - mr_elongation(force, C10 * (1 - h), C01))
        / (2 * h * C10),
        (mr_elongation(force, C10, C01 * (1 + h)) - mr_elongation(force, C10, C01 * (1 - h)))
        / (2 * h * C01)])
    inv = np.linalg.inv(jac.T @ jac)
    r_closed = inv[0, 1] / math.sqrt(inv[0, 0] * inv[1, 1])
    assert -0.99 < r_closed < -0.95
    assert res.correlation[0, 1] == pytest.approx(r_closed, abs=0.01)
    assert res.values[0] == pytest.approx(C10, rel=0.03)


def test_the_specimen_run_is_the_material_alone():
    """A case with catheter entry and fracture (explicit method) still gives a
    quasi-static specimen run: no catheter, no fracture, the clot's contact replaced by a
    clamp; its force-elongation is the closed-form Mooney-Rivlin curve."""
    case = case_from_dict({
        "clot": {"length": "10 mm", "diameter": "3 mm", "slices": 4,
                 "material": {"model": "mooney-rivlin", "c10": f"{C10} kPa",
                              "c01": f"{C01} kPa"}},
        "suction": {"catheter_inner_diameter": "0.068 in"},
        "catheter": {"entry": True, "friction": 0.3}, "failure": {"fracture": True},
        "solver": {"method": "explicit"}}, name="entry")
    spec = specimen_case(case, LENGTH, DIAMETER, 0.6)
    assert not spec.catheter.entry and not spec.failure.fracture
    f = thrombosim.simulate(spec).fields
    loaded = f["load_force"] > 0.01
    stretch = 1 + f["clot_elongation"][loaded] / LENGTH
    np.testing.assert_allclose(f["load_force"][loaded], mr_force(stretch, C10, C01),
                               rtol=1e-6)


def test_zener_constants_from_a_creep_series(tmp_path):
    """Creep of a clamped Zener clot under a constant suction P on its face (sigma = P):
    eps(t) = P / E_inf [1 - E_1 / (E_inf + E_1) exp(-t / tau_c)],
    tau_c = tau (E_inf + E_1) / E_inf (standard linear solid; Findley, Lai & Onaran 1976,
    Creep and Relaxation of Nonlinear Viscoelastic Materials, North-Holland). The data are this
    closed form with 1 % noise; E_inf, E_1 and tau come back within 3 % and their
    intervals from a start off by 1.6 / 0.6 / 1.4."""
    e_inf, e_1, tau, p, length = 20.0, 40.0, 0.1, 3.0, 10e-3  # kPa, kPa, s, kPa, m
    case = case_from_dict({
        "clot": {"length": "10 mm", "diameter": "3 mm", "slices": 4,
                 "material": {"model": "zener", "youngs_modulus": f"{e_inf} kPa",
                              "relaxation_modulus": f"{e_1} kPa",
                              "relaxation_time": f"{tau} s"}},
        "contact": {"model": "bonded", "length": "0 mm"},
        "suction": {"pressure": f"{p} kPa", "profile": "constant"},
        "solver": {"method": "quasi-static", "time_step": "1 ms", "duration": "1.5 s"}},
        name="creep")
    t = np.arange(2e-3, 1.5 + 1e-9, 2e-3)
    tau_c = tau * (e_inf + e_1) / e_inf
    elong = length * p / e_inf * (1 - e_1 / (e_inf + e_1) * np.exp(-t / tau_c))
    elong = elong + 0.01 * elong.max() * np.random.default_rng(1).standard_normal(t.size)
    path = tmp_path / "creep.csv"
    path.write_text("time_s,clot_elongation_mm\n" + "".join(
        f"{float(a)!r},{float(b) * 1e3!r}\n" for a, b in zip(t, elong, strict=True)))
    keys = ["clot.material.youngs_modulus", "clot.material.relaxation_modulus",
            "clot.material.relaxation_time"]
    start = thrombosim.with_overrides(case, {keys[0]: f"{1.6 * e_inf} kPa",
                                             keys[1]: f"{0.6 * e_1} kPa",
                                             keys[2]: f"{1.4 * tau} s"})
    res = fit(start, keys, read_measured(path))
    assert res.converged and not res.warnings, res.warnings
    for j, true in enumerate((e_inf, e_1, tau)):
        assert res.values[j] == pytest.approx(true, rel=0.03), keys[j]
        assert res.ci_low[j] < true < res.ci_high[j], keys[j]


def _example_files(tmp_path, monkeypatch):
    folder = tmp_path / "joint-fit"
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), str(folder)])
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    return folder


def _guide_command(folder, *extra):
    return ["fit", str(folder / "start.toml"), "--data", str(folder / "aspiration.csv"),
            "--data", str(folder / "tensile.csv"), "--free", ",".join(KEYS),
            "--specimen-length", "8 mm", "--specimen-diameter", "4 mm", "--no-figures",
            *extra, "-o", str(folder / "fit")]


def _column(path, j):
    rows = list(csv.reader(path.read_text().splitlines()))[1:]
    return np.array([float(r[j]) for r in rows])


def test_guide_command_and_the_weight_of_each_series(tmp_path, monkeypatch, capsys):
    """The guide's command on the example's files; each series' residuals are divided by
    sigma_k sqrt(n_k / n_mean) with sigma_k the root mean square of its measured values
    (given, about the noise of the example's files, or else the root mean square of the
    measured values): 190 aspiration points do not swamp 60 tensile ones. Each --sigma
    names a column of one file only."""
    folder = _example_files(tmp_path, monkeypatch)
    code = main(_guide_command(folder, "--sigma", 'clot_elongation_mm="0.02 mm"',
                               "--sigma", 'elongation_mm="0.2 mm"'))
    assert code == 0, capsys.readouterr().err
    report = json.loads((folder / "fit" / "fit.json").read_text())
    for key, true in zip(KEYS, (C10, C01, MU), strict=True):
        p = report["parameters"][key]
        assert p["value"] == pytest.approx(true, rel=0.03) and p["ci_low"] < true < p["ci_high"]
    asp, ten = report["series"]
    n = np.array([_column(folder / "aspiration.csv", 0).size,
                  _column(folder / "tensile.csv", 0).size])
    assert [asp["points"], ten["points"]] == n.tolist()
    balance = np.sqrt(n / n.mean())
    assert asp["weight_scale"] == pytest.approx(0.02)
    assert asp["weight"] == pytest.approx(0.02 * balance[0], rel=1e-9)
    assert ten["weight"] == pytest.approx(0.2 * balance[1], rel=1e-9)
    # the weighted residuals of residuals.csv are those whose squares the fit minimised
    w = _column(folder / "fit" / "residuals.csv", 7)
    assert w.size == n.sum()
    assert 0.5 * np.sum(w ** 2) == pytest.approx(report["cost"], rel=1e-4)


def test_a_sigma_column_of_no_file_is_refused(tmp_path, monkeypatch, capsys):
    folder = _example_files(tmp_path, monkeypatch)
    code = main(_guide_command(folder, "--sigma", 'load_force_N="0.01 N"'))
    err = capsys.readouterr().err
    assert code == 2 and "--sigma" in err and "load_force_N" in err
    assert "tensile.csv" in err and "aspiration.csv" in err


BAD_SECOND = {
    "no-time": ("clot_elongation_mm\n0.1\n0.2\n", "missing columns"),
    "wrong-unit": ("time_s,clot_elongation_N\n0.01,0.1\n0.02,0.2\n", "dimension"),
}


@pytest.mark.parametrize("name", sorted(BAD_SECOND))
def test_a_bad_file_among_several_is_named(name, tmp_path, monkeypatch, capsys):
    """With several --data files, the refusal names the file at fault, not the others."""
    folder = _example_files(tmp_path, monkeypatch)
    text, word = BAD_SECOND[name]
    bad = tmp_path / f"{name}.csv"
    bad.write_text(text)
    code = main(["fit", str(folder / "start.toml"), "--data", str(folder / "tensile.csv"),
                 "--data", str(bad), "--free", KEYS[0], "--specimen-length", "8 mm",
                 "--specimen-diameter", "4 mm", "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert str(bad) in err and word in err
    assert "tensile.csv" not in err
    assert not (tmp_path / "out").exists()


def test_series_covariance_is_the_scatter_of_weighted_least_squares():
    """On a straight line fitted to two series of different noise (200 points with sigma 1,
    20 points with sigma 5) and equal weights, the covariance of the estimates computed
    from each draw's residuals averages to the covariance of the estimates over 4000
    independent draws, within 8 % per variance; one pooled variance (s^2 A^-1) would be
    far off for the slope, which the short noisy series dominates."""
    from thrombosim.fit.core import series_covariance

    rng = np.random.default_rng(7)
    x = np.concatenate([np.linspace(0.0, 0.2, 200), np.linspace(0.8, 1.0, 20)])
    noise = np.concatenate([np.full(200, 1.0), np.full(20, 5.0)])
    design = np.column_stack([np.ones_like(x), x])
    truth = np.array([1.0, 2.0])
    estimates, reported, pooled = [], [], []
    for _ in range(4000):
        y = design @ truth + noise * rng.standard_normal(x.size)
        beta, *_ = np.linalg.lstsq(design, y, rcond=None)
        r = design @ beta - y
        cov, singular = series_covariance(design, r, [200, 20], 2)
        assert not singular
        estimates.append(beta)
        reported.append(np.diag(cov))
        pooled.append(np.diag(np.sum(r ** 2) / (x.size - 2)
                              * np.linalg.inv(design.T @ design)))
    empirical = np.var(np.array(estimates), axis=0, ddof=1)
    np.testing.assert_allclose(np.mean(reported, axis=0), empirical, rtol=0.08)
    assert np.mean(pooled, axis=0)[1] < 0.6 * empirical[1]
