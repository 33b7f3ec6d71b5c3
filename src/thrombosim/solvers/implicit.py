"""Implicit solvers: HHT-alpha Newmark (dynamic) and quasi-static equilibrium.

``newmark``: the Hilber-Hughes-Taylor alpha method (Hilber, Hughes & Taylor 1977,
Earthquake Eng. Struct. Dyn. 5:283), ``gamma = 1/2 - alpha``, ``beta = (1 - alpha)^2 / 4``,
``-1/3 <= alpha <= 0``. ``alpha = 0`` is the average-acceleration (trapezoidal) rule:
unconditionally stable, second order, no numerical damping (energy conserved for the
linear undamped chain). ``alpha < 0`` damps the highest frequencies, which helps when the
stick constraint of the wall friction rings; the default is -0.1. Nonlinear springs are
solved by Newton's method with the consistent tangent on each step, with step halving if
Newton does not converge.

Wall friction in the implicit solvers is a penalty-regularised Coulomb law integrated by
a return mapping, as in finite-element contact (e.g. Wriggers, Computational Contact
Mechanics, 2006, ch. 5): each face in contact is tied to an anchor by a stiff tangential
spring (``penalty_factor`` times the stiffest slice spring, so the elastic slip while stuck
is ~1e-3 of a slice's stretch); when the spring force exceeds the capacity (static when
the face was stuck, kinetic when sliding) the anchor slides and the force stays on the
Coulomb circle of the resultant axial + circumferential slip. Being incremental and
implicit, the law has no stick-slip chatter: the state switches at most once per step
and never oscillates within a step.

``quasi-static``: the same residual without inertia and damping, solved at each output
instant; once the suction beats the whole static friction there is no equilibrium, and
the run stops with status ``sliding``.

The whole time loop is compiled with numba, with a hand-written band solver: the
interleaved degrees of freedom [u0, psi0, u1, psi1, ...] give a matrix of bandwidth 2
(mass + stiffness + the positive semi-definite friction tangent, symmetric and positive
definite once a face is held), so Gaussian elimination without pivoting is safe, and no
library band solver can be called from compiled code.
"""

from __future__ import annotations

import logging
import math

import numba
import numpy as np

from thrombosim.model.chain import ChainModel
from thrombosim.model.materials import spring_force
from thrombosim.solvers.base import (
    EXTRACTED,
    NEWTON_FAILED,
    RUNNING,
    SLIDING,
    Run,
    Solver,
    SolverOptions,
    SolverOutput,
    Status,
    register,
)
from thrombosim.solvers.explicit import _weakened

logger = logging.getLogger(__name__)

PENALTY_FACTOR = 1e3
_CHUNK_ROWS = 2000
_MAX_NEWTON = 40
_MAX_HALVINGS = 8



_JIT = {"cache": True, "error_model": "numpy"}


@numba.njit(**_JIT)
def _band_solve(ab, b):  # pragma: no cover - compiled
    """Solve A x = b in place for A in (2, 2) band storage ``ab[2 + i - j, j] = A[i, j]``.

    Gaussian elimination without pivoting; returns False on a zero pivot.
    """
    n = b.size
    for k in range(n - 1):
        piv = ab[2, k]
        if piv == 0.0 or not math.isfinite(piv):
            return False
        for i in range(k + 1, min(k + 3, n)):
            lik = ab[2 + i - k, k] / piv
            ab[2 + i - k, k] = lik
            for j in range(k + 1, min(k + 3, n)):
                ab[2 + i - j, j] -= lik * ab[2 + k - j, j]
    if ab[2, n - 1] == 0.0:
        return False
    for i in range(n):
        for k in range(max(0, i - 2), i):
            b[i] -= ab[2 + i - k, k] * b[k]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, min(i + 3, n)):
            b[i] -= ab[2 + i - j, j] * b[j]
        b[i] /= ab[2, i]
    return True


@numba.njit(**_JIT)
def _profile(t, p_t, p_v):  # pragma: no cover - compiled
    if t >= p_t[-1]:
        return p_v[-1]
    return np.interp(t, p_t, p_v)


@numba.njit(**_JIT)
def _forces(x, xd, fint, kax, length, area, kind, p0, p1, law_index, tx, ty, tn, k_psi, c_ax,
            c_psi):  # pragma: no cover - compiled
    """Internal nodal forces (as K x) and slice tangents for states x (nf, 2)."""
    n = kind.size
    fint[:, :] = 0.0
    for i in range(n):
        j = law_index[i]
        f, k = spring_force(x[i, 0] - x[i + 1, 0], length, area, kind[i], p0[i], p1[i], tx,
                            ty, j, tn[j])
        f += c_ax[i] * (xd[i, 0] - xd[i + 1, 0])
        kax[i] = k
        fp = k_psi[i] * (x[i, 1] - x[i + 1, 1]) + c_psi[i] * (xd[i, 1] - xd[i + 1, 1])
        fint[i, 0] += f
        fint[i + 1, 0] -= f
        fint[i, 1] += fp
        fint[i + 1, 1] -= fp


@numba.njit(**_JIT)
def _friction(x, anchor, cap, k_pen, ffr, ktan, new_anchor, new_stuck):  # pragma: no cover
    """Penalty Coulomb friction with radial return, per face (see module docstring)."""
    for k in range(x.shape[0]):
        ktan[k, :, :] = 0.0
        if cap[k] <= 0.0:
            ffr[k, 0] = 0.0
            ffr[k, 1] = 0.0
            new_anchor[k, 0] = x[k, 0]
            new_anchor[k, 1] = x[k, 1]
            new_stuck[k] = False
            continue
        tx = -k_pen * (x[k, 0] - anchor[k, 0])
        tp = -k_pen * (x[k, 1] - anchor[k, 1])
        mag = math.sqrt(tx * tx + tp * tp)
        if mag <= cap[k]:
            ffr[k, 0] = tx
            ffr[k, 1] = tp
            ktan[k, 0, 0] = k_pen
            ktan[k, 1, 1] = k_pen
            new_anchor[k, 0] = anchor[k, 0]
            new_anchor[k, 1] = anchor[k, 1]
            new_stuck[k] = True
        else:
            nx, npp = tx / mag, tp / mag
            ffr[k, 0] = cap[k] * nx
            ffr[k, 1] = cap[k] * npp
            r = cap[k] * k_pen / mag
            ktan[k, 0, 0] = r * (1.0 - nx * nx)
            ktan[k, 1, 1] = r * (1.0 - npp * npp)
            ktan[k, 0, 1] = -r * nx * npp
            ktan[k, 1, 0] = -r * nx * npp
            new_anchor[k, 0] = x[k, 0] + ffr[k, 0] / k_pen
            new_anchor[k, 1] = x[k, 1] + ffr[k, 1] / k_pen
            new_stuck[k] = False


@numba.njit(**_JIT)
def _step(x0, xd0, xdd0, fint0, fext0, ffr0, anchor, stuck, t1, h, inertia, alpha, gamma,
          beta, mass, fixed, length, area, kind, p0, p1, law_index, tx, ty, tn, k_psi, c_ax,
          c_psi, lo, hi, q_s, q_k, d_c, slip, lc, k_pen, p_t, p_v, load_area, ratio, x, xd,
          xdd, fint, fext, ffr, new_anchor, new_stuck):  # pragma: no cover - compiled
    """One implicit step t1 - h -> t1; fills the new state, returns True if Newton converged."""
    nf = x0.shape[0]
    n = kind.size
    load = load_area * _profile(t1, p_t, p_v)
    fext[:, :] = 0.0
    fext[0, 0] = load
    fext[0, 1] = ratio * load
    cap = np.empty(nf)
    for k in range(nf):
        ov = min(hi[k] + x0[k, 0], lc) - max(lo[k] + x0[k, 0], 0.0)
        cap[k] = _weakened(q_s, q_k, d_c, slip[k], stuck[k]) * ov if ov > 0.0 else 0.0
    for k in range(nf):
        for c in range(2):
            if fixed[k]:
                x[k, c] = 0.0
            elif inertia:
                x[k, c] = x0[k, c] + h * xd0[k, c] + h * h * (0.5 - beta) * xdd0[k, c]
            else:
                x[k, c] = x0[k, c]
    scale_ref = max(abs(load) * (1.0 + ratio), 1e-12)
    for k in range(nf):
        scale_ref = max(scale_ref, abs(fint0[k, 0]), abs(fint0[k, 1]))
    kax = np.empty(n)
    ktan = np.empty((nf, 2, 2))
    prev_dir = np.zeros((nf, 2))
    forced = np.zeros(nf, dtype=np.bool_)
    released = np.zeros(nf, dtype=np.bool_)
    ab = np.empty((5, 2 * nf))
    rhs = np.empty(2 * nf)
    res = np.empty((nf, 2))
    for _ in range(_MAX_NEWTON):
        for k in range(nf):
            for c in range(2):
                if inertia:
                    xdd[k, c] = (x[k, c] - x0[k, c] - h * xd0[k, c]
                                 - h * h * (0.5 - beta) * xdd0[k, c]) / (beta * h * h)
                    xd[k, c] = xd0[k, c] + h * ((1.0 - gamma) * xdd0[k, c] + gamma * xdd[k, c])
                else:
                    xdd[k, c] = 0.0
                    xd[k, c] = 0.0
        _forces(x, xd, fint, kax, length, area, kind, p0, p1, law_index, tx, ty, tn, k_psi,
                c_ax, c_psi)
        _friction(x, anchor, cap, k_pen, ffr, ktan, new_anchor, new_stuck)
        # A sliding face has no stiffness along its slip, so Newton can jump across the
        # narrow stick zone (width 2 cap / k_pen) and back, flipping the friction at every
        # iteration. A face whose slip direction reverses is held stuck (force = elastic
        # trial, stick stiffness) until Newton has converged; it is then released to slide
        # only if its stick force exceeds the capacity, from where its slip direction is
        # the right one (an active-set strategy; it switches each face at most twice).
        for k in range(nf):
            if cap[k] <= 0.0:
                continue
            if not forced[k] and not released[k] and not new_stuck[k]:
                d0, d1 = ffr[k, 0] / cap[k], ffr[k, 1] / cap[k]
                if d0 * prev_dir[k, 0] + d1 * prev_dir[k, 1] < 0.0:
                    forced[k] = True
                prev_dir[k, 0] = d0
                prev_dir[k, 1] = d1
            if forced[k]:
                ffr[k, 0] = -k_pen * (x[k, 0] - anchor[k, 0])
                ffr[k, 1] = -k_pen * (x[k, 1] - anchor[k, 1])
                ktan[k, 0, 0] = k_pen
                ktan[k, 1, 1] = k_pen
                ktan[k, 0, 1] = 0.0
                ktan[k, 1, 0] = 0.0
                new_anchor[k, 0] = anchor[k, 0]
                new_anchor[k, 1] = anchor[k, 1]
                new_stuck[k] = True
        norm = 0.0
        for k in range(nf):
            for c in range(2):
                r1 = fint[k, c] - fext[k, c] - ffr[k, c]
                if inertia:
                    r0 = fint0[k, c] - fext0[k, c] - ffr0[k, c]
                    r = mass[k, c] * xdd[k, c] + (1.0 + alpha) * r1 - alpha * r0
                else:
                    r = r1
                if fixed[k]:
                    r = 0.0
                res[k, c] = r
                norm = max(norm, abs(r))
        if not math.isfinite(norm):
            return False
        if norm <= 1e-10 * scale_ref + 1e-15:
            violated = False
            for k in range(nf):
                if forced[k] and math.hypot(ffr[k, 0], ffr[k, 1]) > cap[k] * (1.0 + 1e-12):
                    forced[k] = False
                    released[k] = True
                    violated = True
            if not violated:
                return True
            continue
        s = 1.0 + alpha if inertia else 1.0
        cs = (1.0 + alpha) * gamma / (beta * h) if inertia else 0.0
        ab[:, :] = 0.0
        for k in range(nf):
            for c in range(2):
                ab[2, 2 * k + c] = mass[k, c] / (beta * h * h) if inertia else 0.0
        for i in range(n):
            ka = s * kax[i] + cs * c_ax[i]
            kp = s * k_psi[i] + cs * c_psi[i]
            for c, kk in ((0, ka), (1, kp)):
                a_, b_ = 2 * i + c, 2 * i + 2 + c
                ab[2, a_] += kk
                ab[2, b_] += kk
                ab[0, b_] -= kk
                ab[4, a_] -= kk
        for k in range(nf):
            ab[2, 2 * k] += s * ktan[k, 0, 0]
            ab[2, 2 * k + 1] += s * ktan[k, 1, 1]
            ab[1, 2 * k + 1] = s * ktan[k, 0, 1]
            ab[3, 2 * k] = s * ktan[k, 1, 0]
        for k in range(nf):
            for c in range(2):
                rhs[2 * k + c] = -res[k, c]
        for k in range(nf):
            if fixed[k]:
                for c in range(2):
                    i = 2 * k + c
                    for off in range(-2, 3):
                        j = i + off
                        if off != 0 and 0 <= j < 2 * nf:
                            ab[2 + i - j, j] = 0.0
                            ab[2 + j - i, i] = 0.0
                    ab[2, i] = 1.0
                    rhs[i] = 0.0
        if not _band_solve(ab, rhs):
            return False
        for k in range(nf):
            for c in range(2):
                x[k, c] += rhs[2 * k + c]
    return False


@numba.njit(**_JIT)
def _run(times, x, xd, xdd, fint, fext, ffr, anchor, stuck, out, inertia, alpha, gamma, beta,
         mass, fixed, length, area, kind, p0, p1, law_index, tx, ty, tn, k_psi, c_ax, c_psi,
         lo, hi, q_s, q_k, d_c, slip, lc, k_pen, p_t, p_v, load_area, ratio, check_extraction,
         check_sliding, row0, n_rows, max_halvings):  # pragma: no cover - compiled
    """Integrate output rows row0+1 .. row0+n_rows; returns (rows done, status, steps, t).

    status: the kernel codes of :mod:`thrombosim.solvers.base`.
    """
    nf = x.shape[0]
    x1 = np.empty_like(x)
    xd1 = np.empty_like(x)
    xdd1 = np.empty_like(x)
    fint1 = np.empty_like(x)
    fext1 = np.empty_like(x)
    ffr1 = np.empty_like(x)
    anchor1 = np.empty_like(x)
    stuck1 = np.empty_like(stuck)
    steps = 0
    for jr in range(n_rows):
        j = row0 + jr + 1
        t0, t1 = times[j - 1], times[j]
        if check_sliding:
            load = load_area * _profile(t1, p_t, p_v) * math.sqrt(1.0 + ratio * ratio)
            total = 0.0
            for k in range(nf):
                ov = min(hi[k] + x[k, 0], lc) - max(lo[k] + x[k, 0], 0.0)
                if ov > 0.0:
                    total += q_s * ov
            if load > total:
                return jr, SLIDING, steps, t1
        sub = 1
        t = t0
        while t < t1 - 1e-12 * (t1 - t0):
            h = (t1 - t0) / sub
            tn1 = min(t + h, t1)
            ok = _step(x, xd, xdd, fint, fext, ffr, anchor, stuck, tn1, tn1 - t, inertia, alpha,
                       gamma, beta, mass, fixed, length, area, kind, p0, p1, law_index, tx, ty,
                       tn, k_psi, c_ax, c_psi, lo, hi, q_s, q_k, d_c, slip, lc, k_pen, p_t,
                       p_v, load_area, ratio, x1, xd1, xdd1, fint1, fext1, ffr1, anchor1,
                       stuck1)
            if not ok:
                sub *= 2
                if sub > 2**max_halvings:
                    return jr, NEWTON_FAILED, steps, t
                continue
            for k in range(nf):
                if stuck1[k]:
                    slip[k] = 0.0
                else:
                    slip[k] += math.hypot(anchor1[k, 0] - anchor[k, 0],
                                          anchor1[k, 1] - anchor[k, 1])
            x[:, :] = x1
            xd[:, :] = xd1
            xdd[:, :] = xdd1
            fint[:, :] = fint1
            fext[:, :] = fext1
            ffr[:, :] = ffr1
            anchor[:, :] = anchor1
            stuck[:] = stuck1
            t = tn1
            steps += 1
        for k in range(nf):
            out[0, j, k] = x[k, 0]
            out[1, j, k] = xd[k, 0]
            out[2, j, k] = x[k, 1]
            out[3, j, k] = xd[k, 1]
            out[4, j, k] = ffr[k, 0]
            out[5, j, k] = ffr[k, 1]
        if check_extraction and x[nf - 1, 0] >= lc:
            return jr + 1, EXTRACTED, steps, t1
    return n_rows, RUNNING, steps, times[row0 + n_rows]


class _ImplicitBase(Solver):
    inertia = True

    def prepare(self, model: ChainModel, options: SolverOptions, times: np.ndarray) -> Run:
        alpha = options.alpha if self.inertia else 0.0
        gamma, beta = 0.5 - alpha, 0.25 * (1.0 - alpha) ** 2
        nf = model.n_faces
        mass = np.ascontiguousarray(np.stack([model.face_mass, model.face_mass_psi], axis=1))
        free = ~model.fixed
        x = np.zeros((nf, 2))
        xd = np.zeros((nf, 2))
        xd[free, 0] = model.initial_velocity if self.inertia else 0.0
        k0 = model.small_strain_modulus * model.area / model.slice_length
        k_pen = PENALTY_FACTOR * float(np.max(np.maximum(k0, model.k_psi)))
        fint = np.zeros((nf, 2))
        kax = np.zeros(model.n_slices)
        args = (model.slice_length, model.area, model.kind, model.p0, model.p1,
                np.ascontiguousarray(model.law_index, dtype=np.int64), model.table_x,
                model.table_y, model.table_n, model.k_psi, model.c_axial, model.c_psi)
        _forces(x, xd, fint, kax, *args)
        fext = np.zeros((nf, 2))
        load0 = model.suction_force(np.array([0.0]))[0]
        fext[0] = load0, model.torsion_ratio * load0
        ffr = np.zeros((nf, 2))
        xdd = np.zeros((nf, 2))
        if self.inertia:
            xdd[free] = (fext - fint)[free] / mass[free]
        initial = {"u": x[:, 0].copy(), "v": xd[:, 0].copy(), "psi": x[:, 1].copy(),
                   "vpsi": xd[:, 1].copy(), "fx": ffr[:, 0].copy(), "fp": ffr[:, 1].copy()}
        run = Run(model, options, times, options.output_step, 1, _CHUNK_ROWS, initial)
        run.data.update(
            x=x, xd=xd, xdd=xdd, fint=fint, fext=fext, ffr=ffr, anchor=np.zeros((nf, 2)),
            stuck=np.ones(nf, dtype=np.bool_), slip=np.zeros(nf), alpha=alpha, gamma=gamma,
            beta=beta, mass=mass, args=args, k_pen=k_pen,
            check=bool(options.stop_on_extraction and model.can_slide),
            sliding_check=(not self.inertia) and model.can_slide)
        return run

    def advance(self, run: Run, row0: int, n_rows: int, buffers: dict[str, np.ndarray]
                ) -> tuple[int, int, float]:
        d, model = run.data, run.model
        out = np.stack([buffers[k][: n_rows + 1] for k in ("u", "v", "psi", "vpsi", "fx",
                                                          "fp")])
        times = run.times[row0:row0 + n_rows + 1]
        done, code, nst, t_end = _run(
            times, d["x"], d["xd"], d["xdd"], d["fint"], d["fext"], d["ffr"], d["anchor"],
            d["stuck"], out, self.inertia, d["alpha"], d["gamma"], d["beta"], d["mass"],
            model.fixed, *d["args"], model.tributary_lo, model.tributary_hi,
            model.friction_static, model.friction_kinetic, model.slip_weakening_distance,
            d["slip"], model.contact_length, d["k_pen"], model.pressure_times,
            model.pressure_values, model.load_area, model.torsion_ratio, d["check"],
            d["sliding_check"], 0, n_rows, _MAX_HALVINGS)
        for j, k in enumerate(("u", "v", "psi", "vpsi", "fx", "fp")):
            buffers[k][: n_rows + 1] = out[j]
        run.steps += int(nst)
        run.step_cuts += max(int(nst) - int(done), 0)
        if code == SLIDING:
            d["sliding_time"] = float(t_end)
        return int(done), int(code), float(t_end)

    def failure_message(self, run: Run, status: Status, t_end: float) -> str:
        return (f"{self.name}: Newton did not converge at t = {t_end:.4g} s even with the "
                f"step cut {2**_MAX_HALVINGS} times; the material law may be outside its "
                "range. No results were written.")

    def finish(self, run: Run, output: SolverOutput, code: int, row: int) -> SolverOutput:
        if code == SLIDING:
            cap = float(np.sum(run.model.capacity(output.u[-1])))
            output.warnings.append(
                f"quasi-static: at t = {run.data['sliding_time']:.4g} s the suction force "
                f"exceeds the static friction {cap:.4g} N: the clot slides and has no "
                "equilibrium; use solver.method = 'newmark' or 'explicit' to follow the "
                "extraction")
        return output


@register
class NewmarkSolver(_ImplicitBase):
    """HHT-alpha Newmark: unconditionally stable, order 2 (alpha = 0) in dt."""

    name = "newmark"
    order = 2
    stability = "unconditional"
    inertia = True


@register
class QuasiStaticSolver(_ImplicitBase):
    """Static equilibrium at every output instant (inertia and damping neglected)."""

    name = "quasi-static"
    order = 0
    stability = "unconditional"
    inertia = False
