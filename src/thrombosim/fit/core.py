"""The fit: case fields estimated from measured series by weighted least squares.

Each free field is a numeric case field (:func:`thrombosim.sweep.spec.field_ref`), bounded
by its field check and started from its value in the case. The residuals are the model,
interpolated at the measured instants, minus the data. The residual of a point of series
``k`` (one measured column, or one material test) is divided by ``sigma_k sqrt(n_k / n_mean)``:
``sigma_k`` is the series' uncertainty (given) or else its scale (the root mean square of its
values), so that series in different units weigh alike, and ``sqrt(n_k / n_mean)`` (``n_k``
its points, ``n_mean`` the mean number of points per series) makes each series weigh alike
whatever its number of points, so that a densely sampled series does not swamp a short one.
Every model evaluation is a run of :func:`thrombosim.simulate`;
``scipy.optimize.least_squares`` (trust-region reflective, within the bounds) minimises
half the sum of their squares.

Uncertainty: with J the Jacobian of the weighted residuals at the solution, J_k its rows of
series k and A = J^T J, the covariance of the estimates is
``A^-1 (sum_k s_k^2 J_k^T J_k) A^-1`` (the sandwich of Huber 1967 and White 1980,
:func:`series_covariance`), where ``s_k^2 = sum(r_k^2) m / (n_k (m - n))`` is the
residual variance of series k (m points, n free fields); each series thus carries the
scatter it shows, whatever weight it was given. With one series this is ``s^2 A^-1``,
``s^2 = sum(r^2) / (m - n)``. The intervals are ``value +- t(m - n) sigma``. An optional
bootstrap refits the data rebuilt as model + residuals drawn with replacement within each
series, and gives percentile intervals.

A material test (force-elongation of a specimen in tension) needs only the material: it is
compared with a quasi-static run of the specimen alone, the case's material with the
specimen's length and diameter, its distal face clamped (``contact.model = "bonded"``,
length 0), no catheter entry, no fracture, and a suction ramp over 1 s on a lumen sized to
pull past the largest measured force; the model's elongation at each measured force is
compared with the measured one. A time series is compared with a run of the whole case.
Both kinds can be fitted together: contact, suction and solver fields then act on the time
series only, the material's on both.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from thrombosim.case.casefile import Case, case_from_dict, with_overrides
from thrombosim.case.units import parse_quantity, si_to, to_unit
from thrombosim.errors import ParameterError, SolverError
from thrombosim.fit.data import Series, SpecimenCurve
from thrombosim.simulation import simulate
from thrombosim.sweep.spec import FieldRef, field_ref

#: A free field whose 100 % change moves the weighted residuals by less than this (root
#: mean square over the points) does not affect the data.
INERT_TOLERANCE = 1e-4
#: Correlation above which two free fields are reported as not separately identifiable.
CORRELATION_LIMIT = 0.95
#: Suction of the specimen run [Pa] and the margin of its force over the largest measured.
SPECIMEN_SUCTION = 100e3
SPECIMEN_FORCE_MARGIN = 1.25


@dataclass(frozen=True)
class FreeField:
    """A fitted field: its reference, start value and bounds [field unit]."""

    ref: FieldRef
    start: float
    lower: float
    upper: float

    @property
    def typical(self) -> float:
        """Scale of the optimiser's variable: the start value, or the range, or 1."""
        if self.start != 0:
            return abs(self.start)
        if math.isfinite(self.upper - self.lower):
            return self.upper - self.lower
        return 1.0


@dataclass
class FitResult:
    """What a fit produced (values in the fields' units).

    Attributes
    ----------
    free : list of FreeField
    values : ndarray
        Estimates [field units].
    std_error, ci_low, ci_high : ndarray
        Standard errors and interval ends [field units]; NaN for a field the data do
        not determine.
    correlation : ndarray
        Correlation matrix of the estimates (NaN rows for undetermined fields).
    cost : float
        Half the sum of the squared weighted residuals at the solution [-].
    points : int
        Number of measured points.
    evaluations : int
        Runs of the model by the optimiser (the Jacobian included).
    converged : bool
    message : str
    case : Case
        The fitted case.
    blocks : list of dict
        Per series: label, source, unit, sigma (uncertainty or scale), weight (the
        divisor of its residuals, sigma sqrt(n_k / n_mean)), data, model and abscissa.
    warnings : list of str
        Identifiability warnings.
    bootstrap : ndarray or None
        Bootstrap estimates, shape ``(N, fields)`` [field units].
    """

    free: list[FreeField]
    values: np.ndarray
    std_error: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    correlation: np.ndarray
    cost: float
    points: int
    evaluations: int
    converged: bool
    message: str
    confidence: float
    case: Case
    blocks: list[dict[str, Any]]
    warnings: list[str] = field(default_factory=list)
    bootstrap: np.ndarray | None = None
    inert: list[bool] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The ``fit.json`` mapping (strict JSON once NaN become null)."""
        params = {}
        for j, f in enumerate(self.free):
            entry = {"value": float(self.values[j]), "unit": f.ref.unit,
                     "start": f.start, "std_error": _num(self.std_error[j]),
                     "ci_low": _num(self.ci_low[j]), "ci_high": _num(self.ci_high[j]),
                     "identifiable": not self.inert[j]}
            if self.bootstrap is not None:
                lo, hi = np.percentile(self.bootstrap[:, j], [50 * (1 - self.confidence),
                                                              50 * (1 + self.confidence)])
                entry.update(bootstrap_low=float(lo), bootstrap_high=float(hi),
                             bootstrap_std=float(np.std(self.bootstrap[:, j], ddof=1)))
            params[f.ref.key] = entry
        keys = [f.ref.key for f in self.free]
        return {
            "case": self.case.name,
            "parameters": params,
            "confidence": self.confidence,
            "correlation": {"keys": keys, "matrix": [[_num(v) for v in row]
                                                     for row in self.correlation]},
            "cost": self.cost,
            "points": self.points,
            "degrees_of_freedom": self.points - len(self.free),
            "residual_std": math.sqrt(2 * self.cost / max(1, self.points - len(self.free))),
            "evaluations": self.evaluations,
            "converged": self.converged,
            "message": self.message,
            "bootstrap_samples": 0 if self.bootstrap is None else len(self.bootstrap),
            "series": [{"label": b["label"], "source": b["source"], "unit": b["unit"],
                        "points": int(len(b["data"])),
                        "weight_scale": float(to_unit(b["sigma"], b["unit"])),
                        "weight": float(to_unit(b["weight"], b["unit"])),
                        "rms_residual": float(to_unit(np.sqrt(np.mean(
                            (b["model"] - b["data"]) ** 2)), b["unit"]))}
                       for b in self.blocks],
            "warnings": list(self.warnings),
        }


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


# ------------------------------------------------------------------------ free fields


def current_value(case: Case, ref: FieldRef) -> float | None:
    """The value of the field ``ref`` in ``case`` [field unit], or ``None`` if unset."""
    node: Any = case.to_dict()
    for part in ref.key.split("."):
        if isinstance(node, list):
            if part.isdigit():
                node = node[int(part)] if int(part) < len(node) else None
                continue
            node = node[0] if len(node) == 1 else None
        node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            return None
    if ref.kind == "quantity" and ref.unit:
        return si_to(parse_quantity(node, ref.unit, ref.key), ref.unit)
    return float(node)


def free_fields(case: Case, keys: list[str]) -> list[FreeField]:
    """The free fields named by ``keys``, started at their value in ``case``.

    Raises
    ------
    ParameterError
        A key that is not a numeric field, a whole-number field, a field the case does
        not set (give a start value with ``--set``), a key given twice.
    """
    out = []
    for key in keys:
        ref = field_ref(key)
        if ref.kind == "integer":
            raise ParameterError("--free", key, "a real-valued field",
                                 hint=f"{key} takes whole numbers: fit it by a sweep")
        if any(f.ref.key == key for f in out):
            raise ParameterError("--free", key, "each field once")
        start = current_value(case, ref)
        if start is None:
            raise ParameterError(key, None, "a start value in the case",
                                 hint=f"the case does not set it: --set {key}=VALUE")
        s = ref.spec
        lower = s.ge if s.ge is not None else s.gt if s.gt is not None else -math.inf
        upper = s.le if s.le is not None else s.lt if s.lt is not None else math.inf
        span = (upper - lower) if math.isfinite(upper - lower) else max(1.0, abs(start))
        if s.gt is not None and s.ge is None:
            lower += 1e-9 * span
        if s.lt is not None and s.le is None:
            upper -= 1e-9 * span
        out.append(FreeField(ref, start, lower, upper))
    if not out:
        raise ParameterError("--free", "", "at least one field, e.g. "
                             "clot.material.youngs_modulus")
    return out


# --------------------------------------------------------------------------- the model


def specimen_case(case: Case, length: float, diameter: float, force_max: float) -> Case:
    """The quasi-static run of a specimen of ``case``'s material in tension.

    Parameters
    ----------
    case : Case
        Source of the material law (one material).
    length, diameter : float
        Specimen gauge length and diameter [m].
    force_max : float
        Largest measured force [N]: the run pulls to :data:`SPECIMEN_FORCE_MARGIN` times it.

    Returns
    -------
    Case
        Distal face clamped, suction ramp over 1 s on a lumen sized for the force, no
        catheter entry, no fracture: the material alone.
    """
    if len(case.materials) != 1:
        raise ParameterError("clot.material", f"{len(case.materials)} materials",
                             "one material for a material test")
    area = SPECIMEN_FORCE_MARGIN * max(force_max, 1e-9) / SPECIMEN_SUCTION
    lumen = math.sqrt(4 * area / math.pi)
    if lumen > 0.0254:
        raise ParameterError("material test", f"{force_max:g} N", "forces up to "
                             f"{SPECIMEN_SUCTION * math.pi * 0.0254 ** 2 / 4 / 1.25:.4g} N")
    data = case.to_dict()
    data.pop("circuit", None)
    data["clot"].update(length=f"{length * 1e3!r} mm", diameter=f"{diameter * 1e3!r} mm")
    material = data["clot"]["material"][0]
    material.pop("end", None)
    material["start"] = "0 mm"
    data["contact"] = {"model": "bonded", "length": "0 mm"}
    data["suction"] = {"pressure": f"{SPECIMEN_SUCTION / 1e3!r} kPa", "profile": "ramp",
                       "rise_time": "1 s", "loaded_area": "catheter-lumen",
                       "catheter_inner_diameter": f"{max(lumen, 2.6e-5) / 0.0254!r} in"}
    data["solver"] = {"method": "quasi-static", "time_step": "5 ms", "duration": "1 s",
                      "stop_on_extraction": False}
    data.pop("catheter", None)  # no catheter entry: the specimen is pulled, not aspirated
    data.setdefault("failure", {})["fracture"] = False
    return case_from_dict(data, name=f"{case.name}-specimen", base_dir=case.base_dir)


class Problem:
    """The weighted residuals of a case against measured series, as a function of the
    free fields (each evaluation a run of :func:`thrombosim.simulate`).

    Parameters
    ----------
    case : Case
        The case; its values of the free fields are the start.
    free : list of FreeField
    series : list of Series or SpecimenCurve
    specimen : tuple of float, optional
        Specimen length and diameter [m] (needed by a material test).
    """

    def __init__(self, case: Case, free: list[FreeField], series: list[Series | SpecimenCurve],
                 specimen: tuple[float, float] | None = None) -> None:
        self.case, self.free, self.series = case, free, list(series)
        self.specimen = specimen
        self.sigma = np.array([self._sigma(s) for s in self.series])
        self.sizes = [len(self._data(s)) for s in self.series]
        self.points = int(sum(self.sizes))
        # each series weighs alike whatever its number of points
        self.balance = np.sqrt(np.array(self.sizes, dtype=float)
                               / (self.points / max(1, len(self.series))))
        self.weight = self.sigma * self.balance
        self.evaluations = 0
        self._cache: dict[tuple, tuple[list[np.ndarray], dict]] = {}
        if self.points <= len(free):
            raise ParameterError("--data", f"{self.points} points", f"more points than free "
                                 f"fields ({len(free)})")
        if any(isinstance(s, SpecimenCurve) for s in self.series) and specimen is None:
            raise ParameterError("--specimen-length", None, "the specimen's length and "
                                 "diameter (--specimen-length, --specimen-diameter) for a "
                                 "material test")
        self._check_series()

    @staticmethod
    def _data(s: Series | SpecimenCurve) -> np.ndarray:
        return s.elongation if isinstance(s, SpecimenCurve) else s.values

    def _sigma(self, s: Series | SpecimenCurve) -> float:
        if s.sigma is not None:
            if not s.sigma > 0:
                raise ParameterError("--sigma", s.sigma, "> 0", hint=s.source)
            return float(s.sigma)
        scale = float(np.sqrt(np.mean(self._data(s) ** 2)))
        if not scale > 0:
            raise ParameterError("--sigma", None, "an uncertainty for a series that is zero "
                                 "throughout", hint=s.source)
        return scale

    def _check_series(self) -> None:
        """Indices within the chain, instants within the run, variables the run has."""
        from thrombosim.simulation import VARIABLES

        n = self.case.clot.slices
        for s in self.series:
            if isinstance(s, SpecimenCurve):
                continue
            if s.variable not in VARIABLES and self.case.suction.profile != "circuit":
                raise ParameterError(s.source, s.variable, "a variable the case computes",
                                     hint="circuit variables need suction.profile = "
                                          "\"circuit\"")
            dims = VARIABLES.get(s.variable, ("t",))[0]
            if dims == "tf" and s.index is not None and not -1 <= s.index <= n:
                raise ParameterError(s.source, s.index, f"a face from 0 to {n}")
            if dims == "ts" and s.index is not None and not 1 <= s.index <= n:
                raise ParameterError(s.source, s.index, f"a slice from 1 to {n}")
            if s.times[-1] > self.case.solver.duration * (1 + 1e-9):
                raise ParameterError(s.source, f"{s.times[-1]:g} s", "instants within the "
                                     f"run (solver.duration = {self.case.solver.duration:g} s)")

    def case_at(self, values: np.ndarray) -> Case:
        """The case with the free fields at ``values`` [field units], validated."""
        return with_overrides(self.case, {f.ref.key: f.ref.override(float(v))
                                          for f, v in zip(self.free, values, strict=True)})

    def model(self, values: np.ndarray) -> tuple[list[np.ndarray], dict]:
        """Model at the measured points of each series [SI], and the curves to plot."""
        key = tuple(float(v) for v in values)
        if key in self._cache:
            return self._cache[key]
        case = self.case_at(values)
        self.evaluations += 1
        out: list[np.ndarray] = []
        curves: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        result = None
        specimen_runs: dict[float, Any] = {}
        level = logging.root.manager.disable
        logging.disable(logging.WARNING)  # a run's physics warnings, once per evaluation
        try:
            for j, s in enumerate(self.series):
                if isinstance(s, SpecimenCurve):
                    fmax = float(s.force[-1])
                    if fmax not in specimen_runs:
                        specimen_runs[fmax] = simulate(specimen_case(
                            case, *self.specimen, fmax)).fields
                    f = specimen_runs[fmax]
                    force, elong = f["load_force"], np.maximum.accumulate(f["clot_elongation"])
                    out.append(np.interp(s.force, force, elong))
                    curves[j] = (force, elong)
                    continue
                if result is None:
                    result = simulate(case)
                y = result.fields[s.variable]
                if y.ndim == 2:
                    col = s.index
                    if _dims(s.variable) == "ts":
                        col -= 1
                    y = y[:, col]
                t = result.output.time
                at = np.interp(s.times, t, y)
                out.append(at - at[0] if s.relative else at)
                curves[j] = (t, y)
        except SolverError as exc:
            shown = ", ".join(f"{f.ref.key} = {v:.6g} {f.ref.unit}".strip()
                              for f, v in zip(self.free, values, strict=True))
            raise SolverError(f"the model failed at {shown}: {exc}") from exc
        finally:
            logging.disable(level)
        self._cache[key] = (out, curves)
        if len(self._cache) > 256:
            self._cache.pop(next(iter(self._cache)))
        return out, curves

    def residuals(self, values: np.ndarray, data: list[np.ndarray] | None = None
                  ) -> np.ndarray:
        """Weighted residuals (model - data) / (sigma sqrt(n_k / n_mean)) of every
        point [-]."""
        model, _ = self.model(values)
        data = data if data is not None else [self._data(s) for s in self.series]
        return np.concatenate([(m - d) / w for m, d, w in
                               zip(model, data, self.weight, strict=True)])


def _dims(name: str) -> str:
    """The dimensions code (``t``, ``ts``, ``tf``) of a result variable."""
    from thrombosim.simulation import CIRCUIT_VARIABLES, VARIABLES

    return {**VARIABLES, **CIRCUIT_VARIABLES}[name][0]


def _solve(problem: Problem, z0: np.ndarray, data: list[np.ndarray] | None,
           max_evaluations: int):
    from scipy.optimize import least_squares

    typical = np.array([f.typical for f in problem.free])
    lo = np.array([f.lower for f in problem.free]) / typical
    hi = np.array([f.upper for f in problem.free]) / typical
    z0 = np.clip(z0, lo, hi)
    return least_squares(lambda z: problem.residuals(z * typical, data), z0,
                         bounds=(lo, hi), method="trf", diff_step=1e-4, x_scale=1.0,
                         max_nfev=max_evaluations, xtol=1e-10, ftol=1e-10, gtol=1e-10)


def series_covariance(jac: np.ndarray, residuals: np.ndarray, sizes, free: int
                      ) -> tuple[np.ndarray, bool]:
    """Covariance of least-squares estimates with one residual variance per series.

    The sandwich ``A^-1 (sum_k s_k^2 J_k^T J_k) A^-1`` (Huber 1967, Proc. Fifth Berkeley
    Symp. 1:221; White 1980, Econometrica 48:817) with A = J^T J and the variance of series
    k estimated from its own residuals, ``s_k^2 = sum(r_k^2) m / (n_k (m - free))``: a
    series keeps the scatter it shows whatever weight it was given. With one series it is
    ``s^2 A^-1``.

    Parameters
    ----------
    jac : ndarray (m, p)
        Jacobian of the weighted residuals [residual per unit of each parameter].
    residuals : ndarray (m,)
        Weighted residuals at the solution [-], the series one after the other.
    sizes : sequence of int
        Points of each series (summing to m).
    free : int
        Number of fitted parameters (the degrees of freedom are m - free).

    Returns
    -------
    cov : ndarray (p, p)
        Covariance [units of the parameters squared].
    singular : bool
        J^T J was singular (its pseudo-inverse used: the fields are not determined one by
        one).
    """
    jac = np.asarray(jac, dtype=float)
    residuals = np.asarray(residuals, dtype=float)
    m = jac.shape[0]
    dof = m - free
    info = jac.T @ jac
    singular = False
    try:  # a near-singular J^T J gives huge variances: honest for correlated fields
        inv = np.linalg.inv(info)
    except np.linalg.LinAlgError:  # singular: the correlations of its pseudo-inverse
        inv = np.linalg.pinv(info)
        singular = True
    meat = np.zeros_like(info)
    for rows in np.split(np.arange(m), np.cumsum(sizes)[:-1]):
        s2_k = float(np.sum(residuals[rows] ** 2)) * m / (rows.size * dof)
        meat += s2_k * (jac[rows].T @ jac[rows])
    return inv @ meat @ inv, singular


def fit(case: Case, keys: list[str], series: list[Series | SpecimenCurve],
        specimen: tuple[float, float] | None = None, confidence: float = 0.95,
        bootstrap: int = 0, seed: int = 0, max_evaluations: int = 200) -> FitResult:
    """Fit the free fields ``keys`` of ``case`` to measured series.

    Parameters
    ----------
    case : Case
        The case; it gives the start values and everything not fitted.
    keys : list of str
        Dotted keys of the free fields (``clot.material.youngs_modulus``).
    series : list of Series or SpecimenCurve
        The measurements (:func:`thrombosim.fit.data.read_measured`).
    specimen : tuple of float, optional
        Specimen length and diameter [m] for a material test.
    confidence : float
        Level of the intervals (0.95).
    bootstrap : int
        Number of bootstrap refits (0: none).
    seed : int
        Random state of the bootstrap draws.
    max_evaluations : int
        Largest number of model runs of the optimiser (each refit of the bootstrap too).

    Returns
    -------
    FitResult
    """
    from scipy import stats

    free = free_fields(case, keys)
    problem = Problem(case, free, series, specimen)
    typical = np.array([f.typical for f in free])
    res = _solve(problem, np.array([f.start for f in free]) / typical, None,
                 max_evaluations)
    values = res.x * typical
    m, n = problem.points, len(free)
    jac = np.asarray(res.jac, dtype=float)
    col_rms = np.linalg.norm(jac, axis=0) / math.sqrt(m)  # per 100 % change of a field
    inert = [bool(c < INERT_TOLERANCE) for c in col_rms]
    dof = m - n
    keep = np.flatnonzero(~np.array(inert))
    cov = np.full((n, n), np.nan)
    singular = False
    if keep.size:
        sub, singular = series_covariance(jac[:, keep] / typical[keep], res.fun,
                                          problem.sizes, n)
        cov[np.ix_(keep, keep)] = sub
    std = np.sqrt(np.abs(np.diag(cov)))
    tq = float(stats.t.ppf(0.5 * (1 + confidence), dof))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    if singular:  # the data do not determine the fields one by one: no finite interval
        std[keep] = np.inf
    warnings: list[str] = []
    for j, f in enumerate(free):
        if inert[j]:
            warnings.append(f"{f.ref.key} does not affect the data (a 100 % change moves "
                            f"the model by {col_rms[j]:.2g} of the series' scale): it is not "
                            "determined by this fit; fix it, or measure what it acts on")
    for a in range(n):
        for b in range(a + 1, n):
            if np.isfinite(corr[a, b]) and abs(corr[a, b]) > CORRELATION_LIMIT:
                warnings.append(f"{free[a].ref.key} and {free[b].ref.key} are strongly "
                                f"correlated (r = {corr[a, b]:+.3f}): the data determine a "
                                "combination of them, not each one; fix one of them")
    model, curves = problem.model(values)
    blocks = []
    for j, s in enumerate(problem.series):
        spec = isinstance(s, SpecimenCurve)
        blocks.append({"label": "elongation (material test)" if spec else s.label,
                       "source": s.source, "unit": s.elongation_unit if spec else s.unit,
                       "x": s.force if spec else s.times, "data": problem._data(s),
                       "model": model[j], "curve": curves[j], "sigma": problem.sigma[j],
                       "weight": problem.weight[j], "specimen": spec,
                       "x_unit": s.force_unit if spec else "s"})
    boot = None
    if bootstrap > 0:
        boot = _bootstrap(problem, res.x, model, bootstrap, seed, max_evaluations) * typical
    return FitResult(free, values, std, values - tq * std, values + tq * std, corr,
                     float(res.cost), m, problem.evaluations, bool(res.success),
                     str(res.message), confidence, problem.case_at(values), blocks,
                     warnings, boot, inert)


def _bootstrap(problem: Problem, z_hat: np.ndarray, model: list[np.ndarray], n: int,
               seed: int, max_evaluations: int) -> np.ndarray:
    """Refits to model + residuals drawn with replacement within each series [scaled]."""
    rng = np.random.default_rng(seed)
    data = [problem._data(s) for s in problem.series]
    resid = [d - mdl for d, mdl in zip(data, model, strict=True)]
    out = np.empty((n, len(z_hat)))
    for k in range(n):
        new = [mdl + rng.choice(r, size=r.size, replace=True)
               for mdl, r in zip(model, resid, strict=True)]
        out[k] = _solve(problem, z_hat, new, max_evaluations).x
    return out


def check_specimen_args(length: str | None, diameter: str | None, case: Case
                        ) -> tuple[float, float] | None:
    """Specimen length and diameter [m] from the options, else from the case's material
    (``specimen_length``, ``specimen_diameter``); ``None`` if neither gives them."""
    m = case.materials[0]
    lv = parse_quantity(length, "mm", "--specimen-length") if length else m.specimen_length
    dv = (parse_quantity(diameter, "mm", "--specimen-diameter") if diameter
          else m.specimen_diameter)
    for name, v in (("--specimen-length", lv), ("--specimen-diameter", dv)):
        if v is not None and not v > 0:
            raise ParameterError(name, v, "a length > 0")
    if lv is None or dv is None:
        return None
    return float(lv), float(dv)


__all__ = ["FitResult", "FreeField", "Problem", "check_specimen_args", "current_value",
           "fit", "free_fields", "specimen_case"]
