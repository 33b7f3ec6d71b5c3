"""Solver contract and registry.

A solver integrates a :class:`~thrombosim.model.chain.ChainModel` over the case's duration and
returns a :class:`SolverOutput`. To add a method:

1. subclass :class:`Solver`, set ``name``, ``order`` (of accuracy in dt) and
   ``stability`` (``"conditional"`` with :meth:`Solver.stable_time_step`, or
   ``"unconditional"``);
2. implement :meth:`Solver.solve`, which must never return non-finite values (raise
   :class:`~thrombosim.errors.SolverError` instead), must honour
   ``solver.stop_on_extraction`` and must record every warning in the output;
3. decorate it with :func:`register`.

Every method is run on the same verification problems in ``tests/validation``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from thrombosim.case.casefile import Case
from thrombosim.errors import ParameterError
from thrombosim.model.chain import ChainModel

ProgressCallback = Callable[[float], None]


@dataclass
class SolverOutput:
    """What a solver returns: states at the output instants and how the run went.

    Attributes
    ----------
    time : ndarray (n,)
        Output instants [s].
    u, v : ndarray (n, N+1)
        Axial displacement [m] and velocity [m/s] of every face.
    psi, vpsi : ndarray (n, N+1)
        Circumferential surface displacement r phi [m] and its rate [m/s].
    friction_axial, friction_circumferential : ndarray (n, N+1)
        Wall friction on every face [N] (axial; circumferential at radius r).
    status : str
        ``completed``, ``extracted`` (stopped when the clot slid clear) or ``sliding``
        (quasi-static: no equilibrium once the load beats the friction).
    extraction_time : float or None
        When the distal face cleared the contact length [s].
    steps_taken : int
        Integration steps (sub-steps included).
    time_step : float
        Integration step used [s].
    stable_time_step : float
        Stability limit of the explicit scheme for this chain [s].
    warnings : list of str
        What the user must know (results may be affected).
    notes : list of str
        How the run went (sub-stepping, step cuts), for the record.
    circuit : dict or None
        Coupled suction circuit (``suction.profile = "circuit"``): ``face_suction`` [Pa],
        ``tip_flow`` [m^3/s], ``aspirated_volume``, ``source_volume``, ``clot_volume``
        [m^3] at the output instants.
    """

    method: str
    time: np.ndarray
    u: np.ndarray
    v: np.ndarray
    psi: np.ndarray
    vpsi: np.ndarray
    friction_axial: np.ndarray
    friction_circumferential: np.ndarray
    status: str
    extraction_time: float | None
    steps_taken: int
    time_step: float
    stable_time_step: float
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    circuit: dict[str, np.ndarray] | None = None


class Solver:
    """Base class of the time integrators (see the module docstring for the rules)."""

    name: str = ""
    order: int = 0
    stability: str = ""

    def solve(self, model: ChainModel, case: Case, progress: ProgressCallback | None = None
              ) -> SolverOutput:  # pragma: no cover - interface
        raise NotImplementedError


SOLVERS: dict[str, type[Solver]] = {}


def register(cls: type[Solver]) -> type[Solver]:
    """Class decorator adding a solver to :data:`SOLVERS` under ``cls.name``."""
    SOLVERS[cls.name] = cls
    return cls


def get_solver(name: str) -> Solver:
    """Instantiate the solver registered as ``name``."""
    if name not in SOLVERS:
        raise ParameterError("solver.method", name, "one of " + ", ".join(sorted(SOLVERS)))
    return SOLVERS[name]()


def output_times(case: Case) -> np.ndarray:
    """Output instants 0, dt, 2 dt, ... up to the duration [s]."""
    n = int(round(case.solver.duration / case.solver.time_step))
    return np.arange(n + 1) * case.solver.time_step
