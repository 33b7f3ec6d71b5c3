"""Benchmark: thrombosim.simulate on the paper case vs scipy's solve_ivp on the same ODE.

The paper-10mm case (6 slices, 5 s, 1 ms output, 2 stable sub-steps) keeps its distal face
stuck (the resistive force is above the suction force), so its ODE is the chain with the
distal face fixed, loaded by the suction ramp. solve_ivp (RK45) integrates that ODE with the
loosest tolerance that is at least as accurate as simulate against a tight DOP853 reference,
so both are timed at matched accuracy, in this process, after warm-up.

Run: python benchmarks/bench_simulate.py [--repeat N]
"""

from __future__ import annotations

import argparse
import logging

import numpy as np
from _timing import best_time
from scipy.integrate import solve_ivp

import thrombosim
from thrombosim.model.chain import _chain_matrix, build_chain


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    case = thrombosim.load_case("paper-10mm")
    result = thrombosim.simulate(case)  # warm-up (numba compile or cache load)
    assert np.all(result.output.v[:, -1] == 0.0), "distal face must stay stuck"
    t_sim = best_time(lambda: thrombosim.simulate(case), args.repeat)
    t_sim_ds = best_time(lambda: thrombosim.simulate(case).dataset, max(5, args.repeat // 3))

    model = build_chain(case)
    k = _chain_matrix(np.full(model.n_slices, case.materials[0].stiffness))[:-1, :-1]
    m = model.face_mass[:-1]
    n = m.size

    def rhs(t, y):
        u, v = y[:n], y[n:]
        f = -k @ u
        f[0] += model.suction_force(np.array([t]))[0]
        return np.concatenate((v, f / m))

    times = result.output.time
    y0 = np.zeros(2 * n)
    ref = solve_ivp(rhs, (0, times[-1]), y0, method="DOP853", t_eval=times, rtol=1e-11,
                    atol=1e-14).y[0]
    err_sim = float(np.max(np.abs(result.output.u[:, 0] - ref)))
    chosen = None
    for rtol in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6):
        sol = solve_ivp(rhs, (0, times[-1]), y0, method="RK45", t_eval=times, rtol=rtol,
                        atol=rtol * 1e-3)
        err = float(np.max(np.abs(sol.y[0] - ref)))
        if err <= err_sim:
            chosen = (rtol, err, sol.nfev)
            break
    assert chosen is not None
    rtol, err_ivp, nfev = chosen
    t_ivp = best_time(lambda: solve_ivp(rhs, (0, times[-1]), y0, method="RK45", t_eval=times,
                                        rtol=rtol, atol=rtol * 1e-3), 3)
    newmark = thrombosim.with_overrides(case, {"solver.method": "newmark"})
    thrombosim.simulate(newmark)
    t_nm = best_time(lambda: thrombosim.simulate(newmark), 3)
    peak = float(np.max(np.abs(ref)))
    print("paper-10mm: 6 slices, 5 s, 1 ms output (10,000 explicit steps)")
    print(f"  simulate (explicit)            {t_sim * 1e3:8.2f} ms   max error "
          f"{err_sim / peak:.2e} of peak displacement")
    print(f"  simulate + xarray dataset      {t_sim_ds * 1e3:8.2f} ms")
    print(f"  solve_ivp RK45 rtol={rtol:.0e}      {t_ivp * 1e3:8.2f} ms   max error "
          f"{err_ivp / peak:.2e}  ({nfev} RHS evaluations)")
    print(f"  simulate (newmark, 5000 steps) {t_nm * 1e3:8.2f} ms")
    print(f"  ratio solve_ivp / simulate     {t_ivp / t_sim:8.1f} x   (target >= 150 x)")
    print(f"  target simulate <= 5 ms: {'met' if t_sim <= 5e-3 else 'NOT met'}")


if __name__ == "__main__":
    main()
