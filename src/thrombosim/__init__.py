"""thrombosim: what happens to a blood clot while an aspiration catheter sucks it out.

>>> import thrombosim
>>> case = thrombosim.load_case("paper-10mm", {"suction.pressure": "20 kPa"})
>>> result = thrombosim.simulate(case)
>>> result.summary["max_elongation_mm"] > 0
True
"""

from thrombosim.case.casefile import Case, load_case, preset_names, with_overrides
from thrombosim.errors import ExternalToolError, ParameterError, SolverError, StabilityError
from thrombosim.simulation import SimulationResult, simulate

__version__ = "0.1.0"

__all__ = [
    "Case",
    "ExternalToolError",
    "ParameterError",
    "SimulationResult",
    "SolverError",
    "StabilityError",
    "load_case",
    "preset_names",
    "simulate",
    "with_overrides",
]
