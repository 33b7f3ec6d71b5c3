"""Exact step-by-step advance of the circuit, with the clot flow as the coupling input.

For a clot solver advancing in steps of dt: over each step the inputs (source suction
p_s, known in advance, and clot flow q_clot = A_face v) are taken linear in time, and the
linear circuit is advanced exactly by the matrix exponential (first-order hold), so the
step is free of any stability limit. The face suction at the end of the step is affine in
the clot flow at the end of the step,

    s_face(t + dt) = s_free + gain * q_clot(t + dt),

which an implicit clot step (Newmark, quasi-static) can solve together with its own
unknowns (the face force is A_face s_face); an explicit step uses s_free + gain * q_n.
"""

from __future__ import annotations

import numpy as np

from thrombosim.suction.circuit import Circuit
from thrombosim.suction.simulate import _foh_matrices, _with_volume_integrators


def step_matrices(circuit: Circuit, dt: float, corked: bool
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold step of the circuit augmented with its volume integrators.

    z = [circuit state, V_in, V_source]; over a step dt with the inputs u = [p_s, q_clot]
    linear in time: ``z1 = phi z0 + g0 u0 + g1 u1``; outputs ``y = cz z + d u`` (face
    suction [Pa], tip inflow [m^3/s]); ``cz`` is C padded with zeros for the integrators.

    Returns
    -------
    phi, g0, g1, cz, d : numpy.ndarray
        Shapes (n+2, n+2), (n+2, 2), (n+2, 2), (2, n+2), (2, 2).
    """
    key = (circuit, float(dt), bool(corked))
    if key not in _STEP_CACHE:
        a, b, c, d = circuit.state_space(corked)
        phi, g0, g1 = _foh_matrices(*_with_volume_integrators(circuit, a, b, c, d), dt)
        cz = np.zeros((2, phi.shape[0]))
        cz[:, : c.shape[1]] = c
        if len(_STEP_CACHE) > 64:
            _STEP_CACHE.clear()
        _STEP_CACHE[key] = (phi, g0, g1, cz, d)
    return tuple(m.copy() for m in _STEP_CACHE[key])


# matrix exponentials cost milliseconds (BLAS thread start-up); sweeps reuse them
_STEP_CACHE: dict = {}


class CircuitStepper:
    """Advance a :class:`Circuit` by fixed steps dt, exactly.

    Parameters
    ----------
    circuit : Circuit
        The aspiration circuit.
    dt : float
        Step [s].
    corked : bool
        Mode of the tip (see :meth:`Circuit.state_space`); change it with :meth:`set_corked`.
    x0 : array_like or None
        Initial state; default :meth:`Circuit.initial_state`.
    t0 : float
        Initial time [s].
    q0 : float
        Clot flow at t0 [m^3/s].

    Attributes
    ----------
    state : numpy.ndarray
        Circuit state (:meth:`Circuit.state_names`).
    aspirated_volume, source_volume, clot_volume : float
        Since t0: volume entered at the tip, reached the source, displaced by the clot
        [m^3] (exact). Balance: aspirated + stored change = source (:meth:`volume_balance`).
    """

    def __init__(self, circuit: Circuit, dt: float, corked: bool = True,
                 x0: np.ndarray | None = None, t0: float = 0.0, q0: float = 0.0) -> None:
        self.circuit = circuit
        self.dt = float(dt)
        self.time = float(t0)
        self.state = circuit.initial_state() if x0 is None else np.asarray(x0, float).copy()
        self.clot_flow = float(q0)
        self.aspirated_volume = 0.0
        self.source_volume = 0.0
        self.clot_volume = 0.0
        self._stored0 = float(circuit.stored_volume(self.state))
        self._matrices: dict[bool, tuple[np.ndarray, ...]] = {}
        self.set_corked(corked)

    def set_corked(self, corked: bool) -> None:
        """Switch the tip between open (blood flows) and corked (clot at the tip)."""
        self.corked = bool(corked)
        if self.corked not in self._matrices:
            a, b, c, d = self.circuit.state_space(self.corked)
            # augmented with the exact volume integrators [V_in, V_source]
            phi, g0, g1 = _foh_matrices(*_with_volume_integrators(self.circuit, a, b, c, d),
                                        self.dt)
            self._matrices[self.corked] = (phi, g0, g1, c, d)

    def _free_state(self) -> np.ndarray:
        phi, g0, g1, _, _ = self._matrices[self.corked]
        p_now, p_next = self.circuit.source_suction([self.time, self.time + self.dt])
        z = np.concatenate([self.state, [0.0, 0.0]])
        return phi @ z + g0 @ np.array([p_now, self.clot_flow]) + g1[:, 0] * p_next

    def face_suction_affine(self) -> tuple[float, float]:
        """(s_free [Pa], gain [Pa s/m^3]) with s_face(t+dt) = s_free + gain q_clot(t+dt)."""
        _, _, g1, c, _ = self._matrices[self.corked]
        n = self.state.size
        return float(c[0] @ self._free_state()[:n]), float(c[0] @ g1[:n, 1])

    def volume_balance(self) -> float:
        """aspirated + (stored - stored at t0) - source [m^3]: zero to round-off."""
        stored = float(self.circuit.stored_volume(self.state)) - self._stored0
        return self.aspirated_volume + stored - self.source_volume

    def advance(self, q_next: float) -> tuple[float, float]:
        """Step to t + dt with the clot flow q_next [m^3/s] at its end.

        Returns
        -------
        face_suction, flow : float
            At t + dt: suction on the clot face [Pa] and flow entering the tip [m^3/s].
        """
        _, _, g1, c, d = self._matrices[self.corked]
        z = self._free_state() + g1[:, 1] * q_next
        n = self.state.size
        self.state = z[:n]
        self.aspirated_volume += float(z[n])
        self.source_volume += float(z[n + 1])
        self.clot_volume += 0.5 * self.dt * (self.clot_flow + float(q_next))
        self.time += self.dt
        self.clot_flow = float(q_next)
        u = np.array([float(self.circuit.source_suction(self.time)), self.clot_flow])
        y = c @ self.state + d @ u
        return float(y[0]), float(y[1])
