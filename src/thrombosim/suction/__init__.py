"""Aspiration circuit from the vacuum source to the clot face, as a bond graph.

- :mod:`.elements`: blood, line sections (Poiseuille R, inertance I, wall compliance C),
  vacuum sources (pump + canister, syringe air pocket, table), catheter tip.
- :mod:`.circuit`: the bond graph and its linear state space (inputs [p_s, q_clot],
  outputs [face suction, flow]) for coupling with the clot solvers.
- :mod:`.coupling`: exact fixed-step advance for a clot solver (face suction affine in
  the clot flow).
- :mod:`.simulate`: stand-alone response p_face(t), Q(t), aspirated volume, time to 90 %.
- :mod:`.devices`: presets of real pumps, syringes, catheters and tubing with citations.
- :mod:`.bgt`: optional cross-check with BondGraphTools.
"""

from thrombosim.suction.circuit import Cell, Circuit
from thrombosim.suction.coupling import CircuitStepper
from thrombosim.suction.devices import LINES, SOURCES, line_preset, make_circuit, source_preset
from thrombosim.suction.elements import (
    Blood,
    Line,
    Source,
    Tip,
    fluid_inertance,
    gas_compliance,
    poiseuille_resistance,
    wall_compliance,
)
from thrombosim.suction.simulate import CircuitResult, simulate_circuit

__all__ = [
    "Blood", "Cell", "Circuit", "CircuitResult", "CircuitStepper", "LINES", "Line", "SOURCES",
    "Source", "Tip",
    "fluid_inertance", "gas_compliance", "line_preset", "make_circuit",
    "poiseuille_resistance", "simulate_circuit", "source_preset", "wall_compliance",
]
