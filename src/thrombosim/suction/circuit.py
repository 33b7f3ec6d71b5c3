"""The aspiration circuit as a bond graph, and its linear state space.

Bond graph (suction s as effort, volume flow Q towards the pump as flow; s Q is the power
the source gives the fluid, s q_clot the power delivered to the clot)::

    Se:s_s(t) -[source]- 0:s_0 - 1 - 0:s_1 - 1 - 0:s_2 ... 1 - 0:s_n - TF:A_face - clot
                                 |     |     |     |       |     |
                              R_1,I_1 C_1 R_2,I_2 C_2   R_n,I_n C_n (+ R_tip when open)

Source blocks: ``pump``  Se -1- R_pump -0(s_0)- C_can ;
               ``syringe``  Se -1- C_pocket (series; s_0 = s_s - V_syringe / C_pocket) ;
               ``table``  ideal Se (s_0 = s_s).

Each line cell k (a whole :class:`~thrombosim.suction.elements.Line` or one of its
``segments``) is a 1-junction carrying R_k and I_k between the 0-junctions of nodes k-1
and k; node k holds the cell's compliance C_k (lumped at its tip side). The last node is
the clot face. There, ``open`` (no clot yet) connects the face to the blood through the
open-tip resistance R_tip; ``corked`` removes it (or keeps a leak) and the clot enters as a
flow source through the transformer TF: A_face (F = A_face s_n, q_clot = A_face v).

Why the network is assembled here rather than by BondGraphTools: BondGraphTools 0.4.6
installs and derives the same equations (checked by ``tests/suction/test_suction_bondgraph.py``
through :mod:`thrombosim.suction.bgt`), but it is a sympy-based package last released in
2022, takes ~3 s to import and ~0.5 s per symbolic derivation, and its simulator needs
scikits.odes; the circuit is linear, so its state-space matrices are written directly from
the graph above in a few lines, with no dependency, and cost microseconds to rebuild in a
parameter sweep. BondGraphTools stays an optional way to see and check the equations.

States, in this order (names from :meth:`Circuit.state_names`):
``[x_src] + [Q_1, s_1, Q_2, s_2, ..., Q_n, s_n]``, x_src being the canister suction s_0
(pump), the suction lost to the syringe's inflow V/C_pocket (syringe), or absent (table).

Equations::

    pump:     C_can dx/dt = (s_s - x) / R_pump - Q_1,          s_0 = x
    syringe:        dx/dt = Q_1 / C_pocket,                    s_0 = s_s - x
    cell k:   I_k dQ_k/dt = s_{k-1} - s_k - R_k Q_k
    node k<n: C_k ds_k/dt = Q_k - Q_{k+1}
    face:     C_n ds_n/dt = Q_n - G_tip s_n - q_clot           (G_tip = 1/R_tip or 1/R_leak or 0)
    outputs:  y = [s_n, Q_in],  Q_in = G_tip s_n + q_clot       (flow entering the tip)

Column separation at the face. A liquid cannot hold a suction beyond its cavitation
suction s_cav = p_atm - p_vapour (:attr:`Blood.cavitation_suction`, 95 kPa for blood at
37 C). A column moving towards the pump that is stopped by the sealed face (the water
hammer of a sudden seal, Joukowsky's rho c v: ~100 kPa for 0.8 m/s in a 0.068 in
catheter) or pulled by a suction step would drive the face node past it; a vapour cavity
then opens between the clot and the column (the discrete vapour cavity model, Bergant,
Simpson and Tijsseling, "Water hammer with column separation: a historical review",
J. Fluids Struct. 22, 2006, 135-171). The face stays at s_cav, the last state keeps the
node's volume balance (cavity volume C_n (s_n - s_cav)) and the column is decelerated by
s_cav until the cavity has closed again::

    cavity:   I_n dQ_n/dt = s_{n-1} - s_cav - R_n Q_n
              C_n ds_n/dt = Q_n - G_tip s_cav - q_clot,        y = [s_cav, G_tip s_cav + q_clot]
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from thrombosim.case.fields import section_to_dict, spec_of
from thrombosim.case.units import format_quantity, parse_quantity, si_to, si_unit
from thrombosim.errors import ParameterError
from thrombosim.model.geometry import circle_area
from thrombosim.suction.devices import LINES, SOURCES, line_preset, source_preset
from thrombosim.suction.elements import Blood, Line, Source, Tip


@dataclass(frozen=True)
class Cell:
    """One lumped R-I-C cell of a line [SI]: resistance, inertance, compliance."""

    name: str
    resistance: float
    inertance: float
    compliance: float


@dataclass(frozen=True)
class Circuit:
    """Aspiration circuit: source, line sections from the source to the tip, tip, blood.

    Attributes
    ----------
    source : Source
        Vacuum source.
    lines : tuple of Line
        Sections in order from the source (pump side) to the catheter tip.
    tip : Tip
        Distal end (open or corked by the clot).
    blood : Blood
        Fluid properties.
    """

    source: Source = field(default_factory=Source)
    lines: tuple[Line, ...] = (Line(name="catheter"),)
    tip: Tip = field(default_factory=Tip)
    blood: Blood = field(default_factory=Blood)

    def __post_init__(self) -> None:
        if len(self.lines) == 0:
            raise ParameterError("circuit.lines", self.lines, "at least one line section")

    # ------------------------------------------------------------------ structure
    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None, path: str = "circuit") -> Circuit:
        """Build from ``{"source": ..., "lines": [...], "tip": {...}, "blood": {...}}``.

        ``source`` and each entry of ``lines`` are either a table of user quantities, a
        preset name of :mod:`thrombosim.suction.devices` (``"penumbra-pump"``,
        ``"catheter-0.068in"``), or a table with a ``preset`` key plus overrides
        (``{"preset": "catheter-0.068in", "length": "150 cm"}``). Lines run from the source
        to the tip. Unknown keys raise :class:`~thrombosim.errors.ParameterError`.
        """
        if data is not None and not isinstance(data, Mapping):
            raise ParameterError(path, data, "a table with source, lines, tip, blood")
        data = dict(data or {})
        allowed = {"source", "lines", "tip", "blood"}
        for key in data:
            if key not in allowed:
                raise ParameterError(f"{path}.{key}", data[key],
                                     "one of the keys " + ", ".join(sorted(allowed)))
        raw_lines = data.get("lines", [{"name": "catheter"}])
        if isinstance(raw_lines, str | Mapping) or not isinstance(raw_lines, Sequence):
            raise ParameterError(f"{path}.lines", raw_lines, "a list of line tables or names")
        if len(raw_lines) == 0:
            raise ParameterError(f"{path}.lines", raw_lines, "at least one line section")
        lines = tuple(Line.from_mapping(_resolve(d, LINES, f"{path}.lines[{j}]"),
                                        f"{path}.lines[{j}]")
                      for j, d in enumerate(raw_lines))
        source = _resolve(data.get("source"), SOURCES, f"{path}.source")
        return cls(source=Source.from_mapping(source, f"{path}.source"),
                   lines=lines,
                   tip=Tip.from_mapping(data.get("tip"), f"{path}.tip"),
                   blood=Blood.from_mapping(data.get("blood"), f"{path}.blood"))

    def to_mapping(self) -> dict[str, Any]:
        """The circuit as a mapping of user quantities that :meth:`from_mapping` reloads."""
        return {"source": _exact_mapping(self.source),
                "lines": [_exact_mapping(line) for line in self.lines],
                "tip": _exact_mapping(self.tip),
                "blood": _exact_mapping(self.blood)}

    def cells(self) -> tuple[Cell, ...]:
        """Lumped cells from the source to the tip (each line split in ``segments``)."""
        out = []
        for line in self.lines:
            n = line.segments
            r, i, c = (line.resistance(self.blood), line.inertance(self.blood),
                       line.compliance(self.blood))
            for j in range(n):
                label = line.name if n == 1 else f"{line.name}:{j + 1}"
                out.append(Cell(label, r / n, i / n, c / n))
        return tuple(out)

    @property
    def has_source_state(self) -> bool:
        """Whether the source block carries a state (pump canister or syringe pocket)."""
        return self.source.kind in ("pump", "syringe")

    def state_names(self) -> list[str]:
        """Names of the states, in the order of the state vector."""
        names = []
        if self.source.kind == "pump":
            names.append("s_canister")
        elif self.source.kind == "syringe":
            names.append("s_syringe_loss")
        for cell in self.cells():
            names += [f"Q[{cell.name}]", f"s[{cell.name}]"]
        return names

    @property
    def face_index(self) -> int:
        """Index of the face suction s_n in the state vector."""
        return len(self.state_names()) - 1

    @property
    def cavitation_suction(self) -> float:
        """Suction at which the blood at the sealed face cavitates [Pa]."""
        return self.blood.cavitation_suction

    @property
    def face_area(self) -> float:
        """Modulus of the transformer: loaded face area A_face [m^2]."""
        d = self.tip.face_diameter or self.lines[-1].inner_diameter
        return circle_area(d)

    def face_force(self, face_suction: np.ndarray | float) -> np.ndarray:
        """Transformer, effort side: axial force on the clot, F = A_face s_face [N]."""
        return self.face_area * np.asarray(face_suction, dtype=float)

    def clot_flow(self, face_velocity: np.ndarray | float) -> np.ndarray:
        """Transformer, flow side: q_clot = A_face v [m^3/s] for a face velocity v [m/s]
        (positive into the catheter)."""
        return self.face_area * np.asarray(face_velocity, dtype=float)

    def source_suction(self, t: np.ndarray | float) -> np.ndarray:
        """Input p_s(t): source suction magnitude [Pa] at time t [s]."""
        return self.source.source_suction(t)

    def source_suction_table(self, t_end: float) -> tuple[np.ndarray, np.ndarray]:
        """Input p_s(t) on [0, t_end] as exact piecewise-linear corners ([s], [Pa])."""
        return self.source.suction_breakpoints(t_end)

    def total_resistance(self, corked: bool = False) -> float:
        """Series resistance from the source to the blood [Pa s / m^3] (pump included)."""
        r = sum(c.resistance for c in self.cells())
        if self.source.kind == "pump":
            r += self.source.pump_resistance()
        if not corked:
            r += self.tip.open_resistance
        elif self.tip.leak_resistance is not None:
            r += self.tip.leak_resistance
        else:
            return math.inf
        return r

    def steady_flow(self, corked: bool = False) -> float:
        """Steady flow at full source vacuum [m^3/s] (syringe: initial flow, pocket intact)."""
        return self.source.suction / self.total_resistance(corked)

    def reynolds_numbers(self, flow: float) -> dict[str, float]:
        """Reynolds number of each line at a flow [m^3/s]; laminar (Poiseuille) needs < ~2000."""
        b = self.blood
        return {line.name: 4.0 * b.density * abs(flow) / (math.pi * line.inner_diameter
                                                            * b.viscosity)
                for line in self.lines}

    def describe(self) -> str:
        """The bond graph as text: junctions, elements and parameter values [SI]."""
        src = self.source
        rows = [f"Se  source ({src.kind}): s_s(t), final {src.suction:.6g} Pa"]
        if src.kind == "pump":
            rows.append(f"  1: R_pump = {src.pump_resistance():.4g} Pa s/m^3")
            rows.append(f"  0: C_canister = {src.pocket_compliance():.4g} m^3/Pa "
                        f"(tau = {src.evacuation_time:g} s)")
        elif src.kind == "syringe":
            rows.append(f"  1: C_pocket (series) = {src.pocket_compliance():.4g} m^3/Pa")
        for cell in self.cells():
            rows.append(f"  1: {cell.name}: R = {cell.resistance:.4g} Pa s/m^3, "
                        f"I = {cell.inertance:.4g} kg/m^4")
            rows.append(f"  0: {cell.name}: C = {cell.compliance:.4g} m^3/Pa")
        rows.append(f"  open tip: R_tip = {self.tip.open_resistance:.4g} Pa s/m^3; corked: "
                    + ("sealed" if self.tip.leak_resistance is None
                       else f"leak R = {self.tip.leak_resistance:.4g} Pa s/m^3"))
        rows.append(f"TF  face: A_face = {self.face_area:.4g} m^2 -> clot (F = A s, q = A v)")
        return "\n".join(rows)

    # --------------------------------------------------------------- state space
    def tip_conductance(self, corked: bool) -> float:
        """Conductance from the blood into the face node, 1/R_tip (open) or 1/R_leak or 0
        (corked) [m^3 / (Pa s)]."""
        if not corked:
            return 1.0 / self.tip.open_resistance
        return 0.0 if self.tip.leak_resistance is None else 1.0 / self.tip.leak_resistance

    def state_space(self, corked: bool = True,
                    tip_conductance: float | None = None) -> tuple[np.ndarray, ...]:
        """Linear state space dx/dt = A x + B u, y = C x + D u.

        Parameters
        ----------
        corked : bool
            ``True``: clot at the tip (face sealed, or leaking through ``tip.leak_resistance``);
            ``False``: open tip, blood flows in through ``tip.open_resistance``. The
            state vector is the same in both modes, so a simulation can switch at contact.

        Returns
        -------
        A, B, C, D : numpy.ndarray
            Shapes (n, n), (n, 2), (2, n), (2, 2). Inputs u = [p_s, q_clot]: source
            suction [Pa] and clot-face volume flow into the catheter A_face v [m^3/s].
            Outputs y = [face suction s_face (positive magnitude) [Pa], flow entering the
            tip Q [m^3/s]]. States as :meth:`state_names` ([Pa] and [m^3/s]).
        tip_conductance : float or None
            Override of the tip conductance [m^3/(Pa s)] (a tip part-way closed); ``None``:
            :meth:`tip_conductance` of the mode.
        """
        g = self.tip_conductance(corked) if tip_conductance is None else float(tip_conductance)
        return tuple(m.copy() for m in _state_space(self, g))

    def initial_state(self) -> np.ndarray:
        """State at t = 0: blood at rest, line at zero suction; canister at full vacuum if
        the pump is ``precharged``."""
        x0 = np.zeros(len(self.state_names()))
        if self.source.kind == "pump" and self.source.precharged:
            x0[0] = self.source.suction
        return x0

    def time_constants(self, corked: bool = True) -> np.ndarray:
        """Time constants -1/Re(lambda) of the circuit's modes [s], slowest first."""
        lam = np.linalg.eigvals(self.state_space(corked)[0])
        tau = -1.0 / lam.real
        return np.sort(tau)[::-1]

    def stored_volume(self, states: np.ndarray) -> np.ndarray:
        """Lumen volume squeezed out of the line by suction, sum C_k s_k [m^3] (states along
        the last axis), the cavity at the face included (its state is the node's volume over
        C_n). d/dt of it is Q_1 - Q_in: what reaches the source beyond the inflow."""
        c = np.array([cell.compliance for cell in self.cells()])
        off = 1 if self.has_source_state else 0
        return np.asarray(states)[..., off + 1::2] @ c

    def source_flow(self, states: np.ndarray) -> np.ndarray:
        """Flow into the canister or syringe, Q_1 [m^3/s] (states along the last axis)."""
        off = 1 if self.has_source_state else 0
        return np.asarray(states)[..., off]


def _exact_text(value: float, unit: str) -> str:
    """``value`` [SI] written in ``unit`` so that it reads back to the same float (else in
    the SI unit of the dimension, which reads back exactly)."""
    for text in (format_quantity(value, unit, digits=12), f"{si_to(value, unit)!r} {unit}"):
        if parse_quantity(text, unit, "value") == value:
            return text
    return f"{float(value)!r} {si_unit(unit)}"


def _exact_mapping(section: Any) -> dict[str, Any]:
    """A section as user quantities that reload to the identical values."""
    out = section_to_dict(section)
    for f in dataclasses.fields(section):
        spec = spec_of(f)
        value = getattr(section, f.name)
        if spec is None or value is None or not spec.unit:
            continue
        if spec.kind == "quantity":
            out[f.name] = _exact_text(value, spec.unit)
        elif spec.kind == "array":
            out[f.name] = [_exact_text(v, spec.unit) for v in value]
            out.pop(f"{f.name}_unit", None)
    return out


def _resolve(raw: Any, presets: Mapping[str, Mapping[str, Any]], path: str) -> Any:
    """A preset name, or a table with a ``preset`` key, expanded to a plain table."""
    if raw is None:
        return None
    if isinstance(raw, str):
        raw = {"preset": raw}
    if not isinstance(raw, Mapping):
        raise ParameterError(path, raw, "a table of keys or a preset name")
    raw = dict(raw)
    name = raw.pop("preset", None)
    if name is None:
        return raw
    if name not in presets:
        raise ParameterError(f"{path}.preset", name, "one of " + ", ".join(sorted(presets)))
    return {**presets[name]["settings"], **raw}


@lru_cache(maxsize=64)
def _state_space(circuit: Circuit, g_tip: float) -> tuple[np.ndarray, ...]:
    cells = circuit.cells()
    src = circuit.source
    off = 1 if circuit.has_source_state else 0
    n = off + 2 * len(cells)
    a = np.zeros((n, n))
    b = np.zeros((n, 2))

    def iq(k: int) -> int:
        return off + 2 * k

    def is_(k: int) -> int:
        return off + 2 * k + 1

    # source block and the suction s_0 it applies to the first cell
    first = iq(0)
    if src.kind == "pump":
        c_can, r_p = src.pocket_compliance(), src.pump_resistance()
        a[0, 0] = -1.0 / (r_p * c_can)
        b[0, 0] = 1.0 / (r_p * c_can)
        a[0, first] = -1.0 / c_can
        a[first, 0] += 1.0 / cells[0].inertance
    elif src.kind == "syringe":
        a[0, first] = 1.0 / src.pocket_compliance()
        b[first, 0] += 1.0 / cells[0].inertance
        a[first, 0] -= 1.0 / cells[0].inertance
    else:
        b[first, 0] += 1.0 / cells[0].inertance
    for k, cell in enumerate(cells):
        # flow equation: I dQ/dt = s_{k-1} - s_k - R Q
        if k > 0:
            a[iq(k), is_(k - 1)] += 1.0 / cell.inertance
        a[iq(k), is_(k)] -= 1.0 / cell.inertance
        a[iq(k), iq(k)] -= cell.resistance / cell.inertance
        # node equation: C ds/dt = Q_k - Q_{k+1}   (last node: - G s - q_clot)
        a[is_(k), iq(k)] += 1.0 / cell.compliance
        if k + 1 < len(cells):
            a[is_(k), iq(k + 1)] -= 1.0 / cell.compliance
        else:
            a[is_(k), is_(k)] -= g_tip / cell.compliance
            b[is_(k), 1] = -1.0 / cell.compliance
    c = np.zeros((2, n))
    d = np.zeros((2, 2))
    c[0, is_(len(cells) - 1)] = 1.0
    c[1, is_(len(cells) - 1)] = g_tip
    d[1, 1] = 1.0
    for arr in (a, b, c, d):
        arr.setflags(write=False)
    return a, b, c, d


def make_circuit(source: str | Source = "penumbra-pump",
                 catheter: str | Line = "catheter-0.068in",
                 tubing: str | Line | None = "tubing-standard",
                 tip: Tip | None = None, blood: Blood | None = None) -> Circuit:
    """Assemble a circuit source -> tubing -> catheter -> tip from presets or elements.

    Parameters
    ----------
    source, catheter, tubing : str or element
        Preset names (:data:`SOURCES`, :data:`LINES`) or built elements; ``tubing=None``
        connects the catheter straight to the source.
    tip, blood : optional
        Defaults: :class:`Tip` (face = catheter lumen, sealed when corked) and
        :class:`Blood`.

    Returns
    -------
    Circuit
        The validated circuit (SI element parameters).
    """
    src = source_preset(source) if isinstance(source, str) else source
    cat = line_preset(catheter) if isinstance(catheter, str) else catheter
    lines = [cat]
    if tubing is not None:
        lines.insert(0, line_preset(tubing) if isinstance(tubing, str) else tubing)
    return Circuit(source=src, lines=tuple(lines), tip=tip or Tip(), blood=blood or Blood())
