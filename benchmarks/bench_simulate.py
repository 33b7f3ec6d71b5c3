"""Benchmark: thrombosim.simulate on the paper case against fair opponents on the same ODE.

The paper-10mm case (6 slices, 5 s, 1 ms output, 2 stable sub-steps) keeps its distal face
stuck (the resistive force is above the suction force), so its ODE is the linear chain with
the distal face fixed, loaded by the suction ramp. The opponents integrate that ODE with
scipy's ``solve_ivp``:

- ``Radau`` and ``LSODA`` with the analytic (constant) Jacobian, the fair choices for a
  stiff linear chain;
- ``RK45`` with a Python right-hand side, for the record.

Each is run at the loosest tolerance that is at least as accurate as ``simulate`` against a
tight DOP853 reference (matched accuracy). Times are paired runs in this process after
warm-up (each opponent call right after a ``simulate`` call), reported as median and
inter-quartile range; no result is kept alive between timed calls.

Run: python benchmarks/bench_simulate.py [--repeat N]
"""

from __future__ import annotations

import argparse
import gc
import logging
import time

import numpy as np
from scipy.integrate import solve_ivp

import thrombosim
from thrombosim.model.chain import _chain_matrix, build_chain

TOLERANCES = (1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7)


def _timed(fn) -> float:
    gc.collect()
    t0 = time.perf_counter()
    fn()  # the result is dropped at once
    return time.perf_counter() - t0


def _stats(x: list[float]) -> str:
    q1, med, q3 = np.percentile(np.asarray(x) * 1e3, [25, 50, 75])
    return f"{med:8.2f} ms [{q1:.2f}-{q3:.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=11)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    case = thrombosim.load_case("paper-10mm")
    result = thrombosim.simulate(case)  # warm-up (numba compile or cache load)
    assert np.all(result.output.v[:, -1] == 0.0), "distal face must stay stuck"
    times = result.output.time
    u_sim = result.output.u[:, 0].copy()
    del result

    model = build_chain(case)
    k = _chain_matrix(np.full(model.n_slices, case.materials[0].stiffness))[:-1, :-1]
    m = model.face_mass[:-1]
    n = m.size
    jac = np.block([[np.zeros((n, n)), np.eye(n)], [-k / m[:, None], np.zeros((n, n))]])

    def rhs(t, y):
        u, v = y[:n], y[n:]
        f = -k @ u
        f[0] += model.suction_force(np.array([t]))[0]
        return np.concatenate((v, f / m))

    y0 = np.zeros(2 * n)
    span = (0.0, float(times[-1]))
    ref = solve_ivp(rhs, span, y0, method="DOP853", t_eval=times, rtol=1e-11,
                    atol=1e-14).y[0]
    peak = float(np.max(np.abs(ref)))
    err_sim = float(np.max(np.abs(u_sim - ref)))

    def opponent(method: str):
        extra = {"jac": lambda t, y: jac} if method in ("Radau", "LSODA") else {}
        for rtol in TOLERANCES:
            def run(rtol=rtol):
                return solve_ivp(rhs, span, y0, method=method, t_eval=times, rtol=rtol,
                                 atol=rtol * 1e-3, **extra)
            sol = run()
            err = float(np.max(np.abs(sol.y[0] - ref)))
            if err <= err_sim:
                return run, rtol, err, sol.nfev
        return None

    print("paper-10mm: 6 slices, 5 s, 1 ms output (10,000 explicit steps); paired runs, "
          f"median [IQR] of {args.repeat}")
    t_sim_all: list[float] = []
    rows = []
    for method in ("Radau", "LSODA", "RK45"):
        found = opponent(method)
        if found is None:
            print(f"  {method}: no tolerance in the list reaches the accuracy of simulate")
            continue
        run, rtol, err, nfev = found
        t_sim, t_opp = [], []
        for _ in range(args.repeat):
            t_sim.append(_timed(lambda: thrombosim.simulate(case)))
            t_opp.append(_timed(run))
        t_sim_all += t_sim
        ratio = np.median(np.asarray(t_opp) / np.asarray(t_sim))
        rows.append((method, rtol, err, nfev, t_opp, ratio))
    print(f"  simulate (explicit)              {_stats(t_sim_all)}   max error "
          f"{err_sim / peak:.2e} of peak displacement")
    for method, rtol, err, nfev, t_opp, ratio in rows:
        jac_note = ", analytic Jacobian" if method != "RK45" else ", Python RHS"
        print(f"  solve_ivp {method:<6} rtol={rtol:.0e}     {_stats(t_opp)}   max error "
              f"{err / peak:.2e} ({nfev} RHS evaluations{jac_note}); paired ratio "
              f"{ratio:.1f}x")
    t_ds = [_timed(lambda: thrombosim.simulate(case).dataset) for _ in range(args.repeat)]
    print(f"  simulate + xarray dataset        {_stats(t_ds)}")
    newmark = thrombosim.with_overrides(case, {"solver.method": "newmark"})
    thrombosim.simulate(newmark)
    t_nm = [_timed(lambda: thrombosim.simulate(newmark)) for _ in range(args.repeat)]
    print(f"  simulate (newmark, 5000 steps)   {_stats(t_nm)}")


if __name__ == "__main__":
    main()
