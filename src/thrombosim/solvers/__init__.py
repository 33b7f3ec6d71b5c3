"""Time integrators behind one registry (see :mod:`thrombosim.solvers.base`).

============  =====  ===================================  =================================
name          order  stability                            notes
============  =====  ===================================  =================================
explicit      1      dt < 2 / omega_max (checked)         the paper's scheme; sub-stepping
newmark       2      unconditional                        HHT-alpha, alpha = 0: trapezoidal
quasi-static  --     unconditional                        equilibrium; stops at slip onset
============  =====  ===================================  =================================
"""

from thrombosim.solvers import explicit, implicit  # noqa: F401  (register the solvers)
from thrombosim.solvers.base import SOLVERS, Solver, SolverOutput, get_solver, register

__all__ = ["SOLVERS", "Solver", "SolverOutput", "get_solver", "register"]
