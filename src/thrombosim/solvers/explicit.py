"""The paper's explicit scheme (Eqs. 5-22): symplectic (semi-implicit) Euler.

Per step: forces from the positions at t_n, ``v_{n+1} = v_n + dt a_n`` (Eqs. 10, 12),
then ``x_{n+1} = x_n + dt v_{n+1}`` (Eq. 6). First order, symplectic (bounded energy
error for the undamped chain), stable only for ``dt < 2 / omega_max`` (PHYSICS.md 6).
Before it runs, the step is compared with that limit: a step above it is refused, or,
with ``solver.substep = true``, split into stable sub-steps while results are written at
the requested step.

Wall friction (Coulomb, static then kinetic) is enforced exactly within each step
without regularisation: the force that would stop the face during the step is compared
with the capacity; within it, the face sticks (its velocity is set to 0); beyond it, the
face slides and the friction is the one that makes the end-of-step slip velocity
opposite to it, with the capacity as magnitude (an implicit, backward-Euler treatment of
the friction law on the resultant of the axial and circumferential slips, as in Moreau's
non-smooth contact dynamics: Moreau 1988, CISM Courses 302:1; Jean 1999, Comput. Methods
Appl. Mech. Eng. 177:235). A sliding
face uses the kinetic coefficient, a stuck one the static coefficient. This removes the
stick-slip chatter of a force computed from the previous velocity.

The loop is compiled with numba: the paper case (10,000 steps) then runs in milliseconds.
"""

from __future__ import annotations

import logging
import math

import numba
import numpy as np

from thrombosim.case.casefile import Case
from thrombosim.errors import SolverError, StabilityError
from thrombosim.model.chain import ChainModel
from thrombosim.model.materials import spring_force
from thrombosim.solvers.base import ProgressCallback, Solver, SolverOutput, output_times, register

logger = logging.getLogger(__name__)

_SUBSTEP_SAFETY = 0.9
_CHUNK_STEPS = 200_000


@numba.njit(cache=True, error_model="numpy")
def _weakened(q_s, q_k, d_c, slip, stuck):  # pragma: no cover - compiled
    """Friction per length after ``slip`` of sliding: linear slip weakening [N/m].

    q_s when stuck; falls linearly to q_k over the slip distance d_c (Ida 1972; Palmer &
    Rice 1973); d_c = 0 is the abrupt static-to-kinetic drop.
    """
    if stuck:
        return q_s
    if d_c <= 0.0:
        return q_k
    w = slip / d_c
    if w >= 1.0:
        return q_k
    return q_s - (q_s - q_k) * w


@numba.njit(cache=True, error_model="numpy")
def _slip_friction(fxs, fps, cap, m, mp):  # pragma: no cover - compiled
    """Friction (fx, fp) of a sliding face: f = cap n with (cap I + s M) n = f*, |n| = 1."""
    if fps == 0.0:
        return (cap if fxs > 0 else -cap), 0.0
    if fxs == 0.0:
        return 0.0, (cap if fps > 0 else -cap)
    mag = math.hypot(fxs, fps)
    s = (mag - cap) / max(m, mp)  # lower bound of the root; g is convex decreasing
    for _ in range(50):
        a = fxs / (cap + s * m)
        b = fps / (cap + s * mp)
        g = a * a + b * b - 1.0
        if abs(g) < 1e-13:
            break
        dg = -2.0 * (m * a * a / (cap + s * m) + mp * b * b / (cap + s * mp))
        s -= g / dg
    nx = fxs / (cap + s * m)
    ny = fps / (cap + s * mp)
    norm = math.hypot(nx, ny)
    return cap * nx / norm, cap * ny / norm


@numba.njit(cache=True, error_model="numpy")
def _profile_value(t, p_t, p_v, hint):  # pragma: no cover - compiled
    """Piecewise-linear profile value at t, held after the last point; returns (value, hint).

    ``hint`` is the segment found at the previous call (times only increase), which makes
    the lookup O(1) per step instead of a search.
    """
    n = p_t.size
    j = hint
    while j < n - 2 and t >= p_t[j + 1]:
        j += 1
    if t >= p_t[n - 1]:
        return p_v[n - 1], j
    w = (t - p_t[j]) / (p_t[j + 1] - p_t[j])
    if w < 0.0:
        w = 0.0
    return p_v[j] + w * (p_v[j + 1] - p_v[j]), j


@numba.njit(cache=True, error_model="numpy")
def _explicit_steps(u, v, psi, vpsi, stuck, fx, fp, t0, dt, n_sub, n_out, out_u, out_v,
                    out_psi, out_vpsi, out_fx, out_fp, row0, mass, mass_psi, length, area,
                    kind, p0, p1, law_index, table_x, table_y, table_n, k_psi, c_ax, c_psi,
                    lo, hi, q_s, q_k, d_c, slip, lc, fixed, p_t, p_v, load_area, ratio,
                    check_extraction, u_limit, circ, t_contact, mats_open, mats_cork, z, ps_t,
                    ps_v, a_c, out_circ, vclot):  # pragma: no cover - compiled
    n = kind.size
    nf = n + 1
    force = np.empty(n)
    shear = np.empty(n)
    t = t0
    seg = 0
    seg_s = 0
    nz = z.size
    zf = np.empty(nz)
    s_face = 0.0
    flow = 0.0
    done = False
    inv_dt = 1.0 / dt
    inv_m = 1.0 / mass
    inv_mp = 1.0 / mass_psi
    # without a torque (ratio 0) the circumferential DOFs stay at rest: skip them
    torsion = ratio != 0.0
    for k in range(nf):
        if psi[k] != 0.0 or vpsi[k] != 0.0:
            torsion = True
    for io in range(n_out):
        for _ in range(n_sub):
            # suction on the face: the profile, or the coupled circuit advanced exactly over
            # the step (first-order hold) with the face load implicit in the clot velocity
            damp0 = 0.0
            corked = False
            q_now = 0.0
            s_free = 0.0
            gain = 0.0
            if circ:
                corked = t >= t_contact
                mats = mats_cork if corked else mats_open
                p_now, seg_s = _profile_value(t, ps_t, ps_v, seg_s)
                p_next, seg_s = _profile_value(t + dt, ps_t, ps_v, seg_s)
                q_now = a_c * v[0] if corked else 0.0
                for a in range(nz):
                    acc = (mats[a, nz] * p_now + mats[a, nz + 1] * q_now
                           + mats[a, nz + 2] * p_next)
                    for b in range(nz):
                        acc += mats[a, b] * z[b]
                    zf[a] = acc
                s_free = mats[nz, nz + 4] * p_next
                gain = mats[nz, nz + 5]
                for a in range(nz):
                    s_free += mats[nz, a] * zf[a]
                    gain += mats[nz, a] * mats[a, nz + 3]
                if corked:
                    load = load_area * s_free
                    damp0 = -load_area * gain * a_c
                else:
                    load = 0.0
            else:
                pv, seg = _profile_value(t, p_t, p_v, seg)
                load = load_area * pv
            for i in range(n):
                j = law_index[i]
                f, _k = spring_force(u[i] - u[i + 1], length, area, kind[i], p0[i], p1[i],
                                     table_x, table_y, j, table_n[j])
                force[i] = f + c_ax[i] * (v[i] - v[i + 1])
                if torsion:
                    shear[i] = (k_psi[i] * (psi[i] - psi[i + 1])
                                + c_psi[i] * (vpsi[i] - vpsi[i + 1]))
                else:
                    shear[i] = 0.0
            for k in range(nf):
                ax = 0.0
                cf = 0.0
                if k < n:
                    ax -= force[k]
                    cf -= shear[k]
                if k > 0:
                    ax += force[k - 1]
                    cf += shear[k - 1]
                mk = mass[k]
                inv_mk = inv_m[k]
                if k == 0:
                    ax += load
                    cf += ratio * (load - damp0 * v[0])
                    if damp0 != 0.0:
                        mk = mass[0] + dt * damp0
                        inv_mk = 1.0 / mk
                if fixed[k]:
                    v[k] = 0.0
                    vpsi[k] = 0.0
                    fx[k] = -ax
                    fp[k] = -cf
                    continue
                ov = min(hi[k] + u[k], lc) - max(lo[k] + u[k], 0.0)
                cap = 0.0
                if ov > 0.0:
                    cap = _weakened(q_s, q_k, d_c, slip[k], stuck[k]) * ov
                if cap > 0.0:
                    fxs = -(mass[k] * v[k] * inv_dt + ax)
                    fps = -(mass_psi[k] * vpsi[k] * inv_dt + cf)
                    if math.hypot(fxs, fps) <= cap:
                        fx[k] = fxs
                        fp[k] = fps
                        v[k] = 0.0
                        vpsi[k] = 0.0
                        stuck[k] = True
                        slip[k] = 0.0
                        continue
                    fx[k], fp[k] = _slip_friction(fxs, fps, cap, mk, mass_psi[k])
                else:
                    fx[k] = 0.0
                    fp[k] = 0.0
                stuck[k] = False
                v[k] = (mass[k] * v[k] + dt * (ax + fx[k])) * inv_mk
                if torsion:
                    vpsi[k] += dt * (cf + fp[k]) * inv_mp[k]
                if cap > 0.0:
                    slip[k] += dt * math.sqrt(v[k] * v[k] + vpsi[k] * vpsi[k])
            for k in range(nf):
                u[k] += dt * v[k]
                if torsion:
                    psi[k] += dt * vpsi[k]
            if circ:
                q_next = a_c * v[0] if corked else 0.0
                for a in range(nz):
                    z[a] = zf[a] + mats[a, nz + 3] * q_next
                s_face = s_free + gain * q_next
                flow = mats[nz + 1, nz + 4] * p_next + mats[nz + 1, nz + 5] * q_next
                for a in range(nz):
                    flow += mats[nz + 1, a] * z[a]
                vclot[0] += 0.5 * dt * (q_now + q_next)
            t += dt
            if not (abs(u[0]) < u_limit and abs(psi[0]) < u_limit):
                return io, 2, t
            if check_extraction and u[n] >= lc:
                done = True
                break
        r = row0 + io + 1
        out_u[r] = u
        out_v[r] = v
        out_psi[r] = psi
        out_vpsi[r] = vpsi
        out_fx[r] = fx
        out_fp[r] = fp
        if circ:
            out_circ[0, r] = s_face
            out_circ[1, r] = flow
            out_circ[2, r] = z[nz - 2]
            out_circ[3, r] = z[nz - 1]
            out_circ[4, r] = vclot[0]
        if done:
            return io + 1, 1, t
    return n_out, 0, t


def stability_message(dt: float, dt_stable: float) -> str:
    """The refusal text for a step above the stability limit."""
    return (f"solver.time_step = {dt * 1e3:.4g} ms is above the stability limit of the "
            f"explicit scheme for this chain, {dt_stable * 1e3:.4g} ms (2 / omega_max, "
            f"omega_max = {2 / dt_stable:.4g} rad/s). Options: a smaller step "
            f"(solver.time_step <= {dt_stable * 1e3:.3g} ms), automatic sub-stepping "
            f"(solver.substep = true, results still at every {dt * 1e3:.4g} ms), or the "
            f"implicit solver (solver.method = \"newmark\").")


@register
class ExplicitSolver(Solver):
    """Symplectic Euler, the paper's spreadsheet scheme (order 1, conditionally stable)."""

    name = "explicit"
    order = 1
    stability = "conditional: dt < 2 / omega_max"

    def solve(self, model: ChainModel, case: Case, progress: ProgressCallback | None = None
              ) -> SolverOutput:
        dt_out = case.solver.time_step
        dt_stable = model.stable_time_step()
        notes: list[str] = []
        if dt_out > dt_stable:
            if not case.solver.substep:
                raise StabilityError(stability_message(dt_out, dt_stable), dt_out, dt_stable)
            n_sub = math.ceil(dt_out / (_SUBSTEP_SAFETY * dt_stable))
            msg = (f"time step {dt_out * 1e3:.4g} ms above the stability limit "
                   f"{dt_stable * 1e3:.4g} ms: {n_sub} sub-steps of {dt_out / n_sub * 1e3:.4g} "
                   "ms per output step")
            logger.info(msg)
            notes.append(msg)
        else:
            n_sub = 1
        dt = dt_out / n_sub
        times = output_times(case)
        n_rows = times.size
        nf = model.n_faces
        out = {k: np.zeros((n_rows, nf)) for k in ("u", "v", "psi", "vpsi", "fx", "fp")}
        u = np.zeros(nf)
        v = np.full(nf, case.clot.initial_velocity)
        v[model.fixed] = 0.0
        psi = np.zeros(nf)
        vpsi = np.zeros(nf)
        stuck = np.zeros(nf, dtype=np.bool_)
        slip = np.zeros(nf)
        fx = np.zeros(nf)
        fp = np.zeros(nf)
        out["v"][0] = v
        check = bool(case.solver.stop_on_extraction and case.contact.model != "bonded")
        u_limit = 1e3 * max(case.clot.length, 1e-3)
        circ = _CircuitArrays(model, case, dt, times)
        row, status, t_end = 0, 0, 0.0
        chunk = max(1, _CHUNK_STEPS // n_sub)
        while row < n_rows - 1 and status == 0:
            n_out = min(chunk, n_rows - 1 - row)
            done, status, t_end = _explicit_steps(
                u, v, psi, vpsi, stuck, fx, fp, times[row], dt, n_sub, n_out, out["u"],
                out["v"], out["psi"], out["vpsi"], out["fx"], out["fp"], row,
                model.face_mass, model.face_mass_psi, model.slice_length, model.area,
                model.kind, model.p0, model.p1, _law_index(model), model.table_x,
                model.table_y, model.table_n, model.k_psi, model.c_axial, model.c_psi,
                model.tributary_lo, model.tributary_hi, model.friction_static,
                model.friction_kinetic, model.slip_weakening_distance, slip,
                model.contact_length, model.fixed,
                model.pressure_times, model.pressure_values, model.load_area,
                model.torsion_ratio, check, u_limit, circ.on, circ.t_contact, circ.open,
                circ.cork, circ.z, circ.ps_t, circ.ps_v, circ.area, circ.out, circ.vclot)
            row += done
            if progress is not None:
                progress(row / (n_rows - 1))
        if status == 2:
            raise SolverError(
                f"the explicit solution diverged at t = {t_end:.4g} s (displacement beyond "
                f"{u_limit * 1e3:.3g} mm): the chain stiffened beyond the stability estimate "
                f"({dt_stable * 1e3:.3g} ms). Use a smaller solver.time_step or "
                "solver.method = \"newmark\". No results were written.")
        n_keep = row + 1
        extraction = t_end if status == 1 else None
        return SolverOutput(
            method=self.name, time=times[:n_keep].copy(),
            u=out["u"][:n_keep], v=out["v"][:n_keep], psi=out["psi"][:n_keep],
            vpsi=out["vpsi"][:n_keep], friction_axial=out["fx"][:n_keep],
            friction_circumferential=out["fp"][:n_keep],
            status="extracted" if status == 1 else "completed", extraction_time=extraction,
            steps_taken=(n_keep - 1) * n_sub, time_step=dt, stable_time_step=dt_stable,
            notes=notes, circuit=circ.result(n_keep))


class _CircuitArrays:
    """The coupled circuit for the kernel: packed step matrices, state, outputs.

    Each mode (open, corked) packs ``phi | g0 | g1`` in its first n+2 rows and
    ``cz | d`` in the last two (see :func:`thrombosim.suction.coupling.step_matrices`).
    """

    def __init__(self, model: ChainModel, case: Case, dt: float, times: np.ndarray) -> None:
        circuit = model.circuit
        self.on = circuit is not None
        if not self.on:
            self.open = self.cork = np.zeros((1, 1))
            self.z = np.zeros(1)
            self.ps_t = self.ps_v = np.zeros(2)
            self.area, self.t_contact = 0.0, 0.0
            self.out = np.zeros((5, 1))
            self.vclot = np.zeros(1)
            return
        from thrombosim.suction.coupling import step_matrices

        self.circuit = circuit
        self.open, self.cork = (self._pack(*step_matrices(circuit, dt, c)) for c in (False, True))
        nz = self.open.shape[1] - 6
        self.z = np.zeros(nz)
        self.z[: nz - 2] = circuit.initial_state()
        fine = np.linspace(0.0, times[-1], 2001)
        self.ps_t = fine
        self.ps_v = np.asarray(circuit.source_suction(fine), dtype=float)
        self.area = circuit.face_area
        self.t_contact = case.suction.contact_time
        self.out = np.zeros((5, times.size))
        self.vclot = np.zeros(1)

    @staticmethod
    def _pack(phi, g0, g1, cz, d) -> np.ndarray:
        nz = phi.shape[0]
        m = np.zeros((nz + 2, nz + 6))
        m[:nz, :nz] = phi
        m[:nz, nz:nz + 2] = g0
        m[:nz, nz + 2:nz + 4] = g1
        m[nz:, :nz] = cz
        m[nz:, nz + 4:] = d
        return m

    def result(self, n: int) -> dict[str, np.ndarray] | None:
        if not self.on:
            return None
        names = ("face_suction", "tip_flow", "aspirated_volume", "source_volume",
                 "clot_volume")
        out = {k: self.out[j, :n].copy() for j, k in enumerate(names)}
        out["final_state"] = self.z[:-2].copy()
        out["initial_state"] = self.circuit.initial_state()
        return out


def _law_index(model: ChainModel) -> np.ndarray:
    return np.ascontiguousarray(model.law_index, dtype=np.int64)
