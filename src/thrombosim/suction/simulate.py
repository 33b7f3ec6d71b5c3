"""Stand-alone time response of the aspiration circuit (no clot mechanics).

The circuit is linear, so each time step is integrated exactly for inputs varying linearly
over the step (first-order hold, matrix exponential): no stability limit, even though the
open-tip and wall-compliance modes are micro-seconds fast while the pump's are seconds.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from thrombosim.errors import ParameterError
from thrombosim.suction.circuit import Circuit
from thrombosim.suction.elements import ATMOSPHERIC_PRESSURE

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CircuitResult:
    """Time response of the circuit.

    Attributes
    ----------
    time : numpy.ndarray
        [s].
    face_suction : numpy.ndarray
        Suction at the clot face / tip, positive magnitude [Pa].
    flow : numpy.ndarray
        Flow entering the catheter tip (blood, leak, clot displacement) [m^3/s].
    aspirated_volume : numpy.ndarray
        Integral of ``flow`` from t[0] [m^3].
    blood_volume : numpy.ndarray
        Blood drawn from the patient: ``aspirated_volume`` minus the volume displaced by the
        clot face, int q_clot dt [m^3].
    source_flow : numpy.ndarray
        Flow into the canister or syringe [m^3/s].
    source_volume : numpy.ndarray
        Integral of ``source_flow`` [m^3].
    stored_volume : numpy.ndarray
        Lumen volume squeezed out by the walls contracting under suction, sum C_k s_k
        [m^3]. Volume balance: aspirated + (stored - stored[0]) = source volume.
    source_suction : numpy.ndarray
        Input p_s(t) [Pa].
    face_force : numpy.ndarray
        A_face s_face [N].
    states : numpy.ndarray
        (time, state) [SI]; names in ``state_names``.
    state_names : list of str
    time_to_90 : float
        First instant at which the face suction reaches 90 % of the source vacuum [s];
        ``nan`` if never.
    contact_time : float
        Instant the tip was corked [s] (``inf``: never).
    """

    time: np.ndarray
    face_suction: np.ndarray
    flow: np.ndarray
    aspirated_volume: np.ndarray
    blood_volume: np.ndarray
    source_flow: np.ndarray
    source_volume: np.ndarray
    stored_volume: np.ndarray
    source_suction: np.ndarray
    face_force: np.ndarray
    states: np.ndarray
    state_names: list[str] = field(default_factory=list)
    time_to_90: float = math.nan
    contact_time: float = math.inf

    def summary(self) -> dict[str, float]:
        """Headline numbers in user units (kPa, mL, mL/s, s, N)."""
        return {
            "max_face_suction_kPa": float(self.face_suction.max() / 1e3),
            "final_face_suction_kPa": float(self.face_suction[-1] / 1e3),
            "max_flow_mL_s": float(self.flow.max() * 1e6),
            "aspirated_volume_mL": float(self.aspirated_volume[-1] * 1e6),
            "blood_volume_mL": float(self.blood_volume[-1] * 1e6),
            "time_to_90_s": float(self.time_to_90),
            "rise_90_after_contact_s": float(self.time_to_90 - self.contact_time)
            if math.isfinite(self.contact_time) else math.nan,
            "peak_face_force_N": float(self.face_force.max()),
        }


def _foh_matrices(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """Phi, Gamma0, Gamma1 with x1 = Phi x0 + Gamma0 u0 + Gamma1 u1 for u linear on [0, dt]."""
    n, m = b.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = a * dt
    big[:n, n:n + m] = b * dt
    big[n:n + m, n + m:] = np.eye(m)
    e = scipy.linalg.expm(big)
    phi, g1, g2 = e[:n, :n], e[:n, n:n + m], e[:n, n + m:]
    return phi, g1 - g2, g2


def _clot_flow_samples(clot_flow: Callable | np.ndarray | None, t: np.ndarray) -> np.ndarray:
    if clot_flow is None:
        return np.zeros_like(t)
    if callable(clot_flow):
        return np.asarray([float(clot_flow(ti)) for ti in t])
    q = np.asarray(clot_flow, dtype=float)
    if q.shape != t.shape:
        raise ParameterError("clot_flow", f"array of shape {q.shape}",
                             f"a callable or an array of shape {t.shape}")
    return q


def _crossing_time(t: np.ndarray, y: np.ndarray, level: float) -> float:
    above = np.nonzero(y >= level)[0]
    if above.size == 0:
        return math.nan
    j = above[0]
    if j == 0:
        return float(t[0])
    return float(t[j - 1] + (level - y[j - 1]) * (t[j] - t[j - 1]) / (y[j] - y[j - 1]))


def simulate_circuit(circuit: Circuit, t: np.ndarray,
                     clot_flow: Callable[[float], float] | np.ndarray | None = None,
                     contact_time: float = 0.0, x0: np.ndarray | None = None) -> CircuitResult:
    """Integrate the circuit over the instants ``t``.

    Parameters
    ----------
    circuit : Circuit
        The aspiration circuit.
    t : array_like
        Increasing instants [s], starting at the switch-on of the source (t[0] >= 0).
    clot_flow : callable, array or None
        Volume flow drawn in by the moving clot face, q_clot = A_face v [m^3/s]:
        a function of time, samples at ``t``, or ``None`` for a clot at rest.
    contact_time : float
        Instant the clot corks the tip [s]: the tip is open (blood flows) before, corked
        after. 0 (default): corked from the start; ``math.inf``: never corked. The step
        from t[k] to t[k+1] is corked when t[k] >= contact_time (put contact_time in
        ``t``); outputs at t[k+1] are those at the end of that step.
    x0 : array_like or None
        Initial state; default :meth:`Circuit.initial_state`.

    Returns
    -------
    CircuitResult
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ParameterError("t", f"array of {t.size} instants", "at least two increasing times")
    q_clot = _clot_flow_samples(clot_flow, t)
    p_s = circuit.source_suction(t)
    u = np.column_stack([p_s, q_clot])
    x = circuit.initial_state() if x0 is None else np.asarray(x0, dtype=float).copy()
    modes = {c: circuit.state_space(corked=c) for c in (False, True)}
    augmented = {c: _with_volume_integrators(circuit, *modes[c]) for c in modes}
    cache: dict[tuple, tuple[np.ndarray, ...]] = {}
    n = x.size
    z = np.concatenate([x, [0.0, 0.0]])
    states = np.empty((t.size, n + 2))
    states[0] = z
    corked = t >= contact_time
    closing = circuit.tip.closing_time
    g_of_step = np.full(t.size, np.nan)  # tip conductance of a step inside the closure
    if closing > 0 and math.isfinite(contact_time):
        xi = (0.5 * (t[:-1] + t[1:]) - contact_time) / closing
        inside = (xi > 0) & (xi < 1) & corked[:-1]
        # closure fraction on a grid of CLOSURE_LEVELS values, so that a long closure needs
        # at most that many matrix exponentials (flow staircase error <= Q0 / (2 levels))
        xi = (np.floor(xi * CLOSURE_LEVELS) + 0.5) / CLOSURE_LEVELS
        r_rest = circuit.total_resistance(corked=False) - circuit.tip.open_resistance
        g_of_step[:-1][inside] = 1.0 / (circuit.tip.open_resistance
                                        + r_rest * xi[inside] / (1.0 - xi[inside]))
    for k in range(t.size - 1):
        mode = bool(corked[k])
        dt = float(t[k + 1] - t[k])
        if math.isfinite(g_of_step[k]):
            key = (float(g_of_step[k]), round(dt, 15))
            if key not in cache:
                mats = circuit.state_space(tip_conductance=g_of_step[k])
                cache[key] = _foh_matrices(*_with_volume_integrators(circuit, *mats), dt)
        else:
            key = (mode, round(dt, 15))
            if key not in cache:
                cache[key] = _foh_matrices(*augmented[mode], dt)
        phi, g0, g1 = cache[key]
        z = phi @ z + g0 @ u[k] + g1 @ u[k + 1]
        states[k + 1] = z
    volumes, states = states[:, n:], states[:, :n]
    # conductance that produced each sample: that of the step ending there
    g_mode = np.where(corked, circuit.tip_conductance(True), circuit.tip_conductance(False))
    g_sample = np.empty(t.size)
    g_sample[0] = g_mode[0]
    g_sample[1:] = np.where(np.isfinite(g_of_step[:-1]), g_of_step[:-1], g_mode[:-1])
    face = states[:, -1]
    flow = g_sample * face + q_clot
    src_flow = circuit.source_flow(states)
    aspirated = volumes[:, 0]
    # q_clot is linear over each step (first-order hold): the trapezoid rule is exact
    clot_volume = np.concatenate([[0.0], np.cumsum(0.5 * (q_clot[1:] + q_clot[:-1])
                                                   * np.diff(t))])
    result = CircuitResult(
        time=t, face_suction=face, flow=flow, aspirated_volume=aspirated,
        blood_volume=aspirated - clot_volume,
        source_flow=src_flow, source_volume=volumes[:, 1],
        stored_volume=circuit.stored_volume(states), source_suction=p_s,
        face_force=circuit.face_force(face), states=states,
        state_names=circuit.state_names(),
        time_to_90=_crossing_time(t, face, 0.9 * circuit.source.suction),
        contact_time=float(contact_time) if contact_time > t[0] or math.isinf(contact_time)
        else float(t[0]))
    _check_validity(circuit, result)
    return result


#: Largest suction blood can sustain before it boils/outgasses: atmosphere minus the vapour
#: pressure of water at 37 C (6.3 kPa) [Pa].
CAVITATION_SUCTION = ATMOSPHERIC_PRESSURE - 6.3e3


#: Number of tip-conductance levels a gradual closure is divided into.
CLOSURE_LEVELS = 100


def _check_validity(circuit: Circuit, result: CircuitResult) -> None:
    """Log where the linear model leaves its range of validity."""
    re_max = max(circuit.reynolds_numbers(float(np.max(np.abs(result.flow)))).values())
    if re_max > 2000:
        log.warning("Reynolds number %.0f > 2000 in the lines: Poiseuille resistance "
                    "underestimates the losses", re_max)
    node_suction = result.states[:, (1 if circuit.has_source_state else 0) + 1::2]
    peak = float(node_suction.max())
    if peak > CAVITATION_SUCTION:
        log.warning("peak suction %.0f kPa in the line exceeds the cavitation limit (%.0f kPa):"
                    " a real line would cavitate (water hammer of a sudden stop); the linear "
                    "model overestimates this transient", peak / 1e3, CAVITATION_SUCTION / 1e3)
    if circuit.source.kind in ("pump", "syringe"):
        taken = float(result.source_volume.max())
        if taken > circuit.source.volume:
            log.warning("%.1f mL drawn into the %s exceeds its %.1f mL air volume: it is full",
                        taken * 1e6, circuit.source.kind, circuit.source.volume * 1e6)


def _with_volume_integrators(circuit: Circuit, a: np.ndarray, b: np.ndarray, c: np.ndarray,
                             d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Append the states V_in = int Q_in dt and V_src = int Q_1 dt (exact volumes)."""
    n = a.shape[0]
    a2 = np.zeros((n + 2, n + 2))
    b2 = np.zeros((n + 2, b.shape[1]))
    a2[:n, :n] = a
    b2[:n] = b
    a2[n, :n] = c[1]
    b2[n] = d[1]
    a2[n + 1, 1 if circuit.has_source_state else 0] = 1.0
    return a2, b2
