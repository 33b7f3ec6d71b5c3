"""The case: validated, frozen parameter sections with units, and how to load one.

A case file is TOML with the sections ``[clot]``, ``[clot.material]`` (or a list
``[[clot.material]]``), ``[contact]``, ``[suction]``, ``[solver]`` and ``[failure]``.
Quantities are strings with units (``"3 mm"``, ``"30 kPa"``, ``"-700 mmHg"``,
``"0.45 N/mm"``), parsed by pint and stored in SI. Every field is checked when the case is
built; cross-field consistency (contact longer than the clot, materials that do not tile
the clot, ...) is checked in :func:`validate_case`.

Sign convention of the suction pressure: ``suction.pressure`` is the vacuum that pulls
the clot into the catheter, the gauge pressure at the clot face relative to the blood
pressure behind the clot. Pump data sheets write it negative (-86.8 kPa, -25.6 inHg), the
paper positive (30 kPa); both are accepted and mean the same suction. It is stored as its
magnitude [Pa] and must not exceed one atmosphere (a vacuum cannot pull harder).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomllib

from thrombosim.case.fields import (
    array,
    build_section,
    choice,
    flag,
    integer,
    number,
    quantity,
    reference_rows,
    section_to_dict,
    text,
)
from thrombosim.case.units import format_quantity, parse_quantity
from thrombosim.errors import ParameterError

ATMOSPHERE = 101325.0  # [Pa]
PRESET_DIR = Path(__file__).parent / "presets"

MATERIAL_MODELS = ("linear", "table", "specimen", "mooney-rivlin", "paper-spring")


@dataclass(frozen=True)
class ClotParameters:
    """Geometry, mass and damping of the clot (``[clot]``)."""

    length: float = quantity("mm", "10 mm", "clot length L", gt=0, le=500)
    diameter: float = quantity("mm", "3 mm", "clot diameter d (artery lumen)", gt=0, le=30)
    slices: int = integer(6, "number of slices N of the chain", ge=1, le=5000)
    density: float = quantity("kg/m^3", "1050 kg/m^3", "clot density; slice mass = rho A0 L/N",
                              gt=100, le=5000)
    mass: float | None = quantity("g", None, "total clot mass M; overrides density (paper: 1 g)",
                                  gt=0, le=1000)
    poisson_ratio: float = number(0.49, "Poisson ratio of the clot", ge=0, lt=0.5)
    initial_velocity: float = quantity("m/s", "0 m/s", "initial axial velocity of every slice",
                                       ge=-10, le=10)
    damping: float | None = quantity("N*s/m", None, "viscous damper per spring c", ge=0)
    damping_ratio: float | None = number(None, "damping ratio of the first axial mode "
                                         "(stiffness-proportional dampers)", ge=0, le=2)
    section: str = choice("poisson", ("poisson", "incompressible"),
                          "reduced section for stress: A0 (1 - nu eps)^2, or A0 / lambda")
    lateral_stress: str = choice("zero", ("zero", "contact-pressure"),
                                 "sigma_y in Mohr's circle: 0, or -p inside the contact length")


@dataclass(frozen=True)
class MaterialParameters:
    """One clot material law (``[clot.material]`` or an entry of ``[[clot.material]]``).

    ``model`` selects which fields apply:

    - ``linear``: ``youngs_modulus``.
    - ``table``: ``strain`` and ``stress`` lists (engineering values).
    - ``specimen``: ``force`` and ``displacement`` measured on a specimen of
      ``specimen_length`` and ``specimen_diameter`` (converted to stress-strain).
    - ``mooney-rivlin``: ``c10``, ``c01`` (uniaxial, incompressible).
    - ``paper-spring``: the paper's raw stiffness of one spring, ``stiffness`` or
      ``force``/``displacement`` pairs per spring. Does not converge in N (warned).

    ``start`` and ``end`` place the material along the clot, measured from the proximal
    (catheter) face; each slice takes the material at its centre.
    """

    model: str = choice("linear", MATERIAL_MODELS, "material law")
    youngs_modulus: float | None = quantity("kPa", None, "Young's modulus E (linear)", gt=0,
                                            le=1e6)
    c10: float | None = quantity("kPa", None, "Mooney-Rivlin C10", ge=0, le=1e6)
    c01: float | None = quantity("kPa", None, "Mooney-Rivlin C01", ge=0, le=1e6)
    strain: tuple | None = array("", "engineering strains of the table", gt=-1, le=20)
    stress: tuple | None = array("kPa", "engineering stresses of the table")
    force: tuple | None = array("N", "measured forces (specimen or paper-spring)")
    displacement: tuple | None = array("mm", "measured displacements (specimen, paper-spring)")
    specimen_length: float | None = quantity("mm", None, "specimen gauge length", gt=0)
    specimen_diameter: float | None = quantity("mm", None, "specimen diameter", gt=0)
    stiffness: float | None = quantity("N/mm", None, "paper-spring stiffness K of one spring",
                                       gt=0, le=1e4)
    start: float = quantity("mm", "0 mm", "where this material starts, from the proximal face",
                            ge=0)
    end: float | None = quantity("mm", None, "where it ends (default: the distal face)", gt=0)


@dataclass(frozen=True)
class ContactParameters:
    """Press fit of the distal clot in the artery and friction (``[contact]``)."""

    model: str = choice("press-fit", ("press-fit", "resistive-force", "bonded"),
                        "press-fit: Lame pressure x friction; resistive-force: given force; "
                        "bonded: distal contact length held fixed")
    length: float = quantity("mm", "6 mm", "distal contact length L_c (bonded: 0 = clamp "
                             "the distal face)", ge=0, le=500)
    interference: float = quantity("mm", "0.04 mm", "interference delta of the press fit",
                                   ge=0, le=5)
    interference_convention: str = choice("diametral", ("diametral", "radial"),
                                          "delta is the diameter excess, or the radius excess")
    friction_static: float = number(0.4, "static friction coefficient mu_s", ge=0, le=5)
    friction_kinetic: float | None = number(None, "kinetic friction coefficient mu_k "
                                            "(default: mu_s)", ge=0, le=5)
    slip_weakening_distance: float = quantity("mm", "0.1 mm", "slip over which the friction "
                                              "falls from static to kinetic (0: at once)",
                                              ge=0, le=10)
    artery_outer_diameter: float = quantity("mm", "5 mm", "outer diameter d_o of the artery",
                                            gt=0, le=50)
    artery_youngs_modulus: float = quantity("MPa", "0.11 MPa", "artery Young's modulus E_o",
                                            gt=0, le=1e4)
    artery_poisson_ratio: float = number(0.45, "artery Poisson ratio nu_o", ge=0, lt=0.5)
    clot_youngs_modulus: float | None = quantity("MPa", None, "clot modulus E_i for the Lame "
                                                 "formula (default: material small-strain E)",
                                                 gt=0, le=1e4)
    resistive_force: float | None = quantity("N", None, "static resistive force "
                                             "(model resistive-force)", gt=0, le=100)


@dataclass(frozen=True)
class SuctionParameters:
    """Suction load on the proximal face and the torque of a helical tip (``[suction]``)."""

    pressure: float = quantity("kPa", "30 kPa", "suction (vacuum) at the clot face; negative "
                               "gauge or positive magnitude, same meaning", ge=-101.325,
                               le=101.325)
    profile: str = choice("ramp", ("constant", "ramp", "table", "circuit"),
                          "time profile of the suction pressure; circuit: computed by the "
                          "[circuit] model of pump, tubing and catheter, coupled to the clot")
    rise_time: float = quantity("s", "0.5 s", "ramp from 0 to the full pressure (ramp)", gt=0)
    table: str | None = text(None, "CSV file with columns time, pressure (profile table); "
                             "relative to the case file")
    table_time_unit: str = text("s", "unit of the table's time column")
    table_pressure_unit: str = text("kPa", "unit of the table's pressure column")
    loaded_area: str = choice("clot-face", ("clot-face", "catheter-lumen"),
                              "area the suction acts on")
    catheter_inner_diameter: float | None = quantity("in", None, "catheter lumen diameter "
                                                     "(loaded_area catheter-lumen)", gt=0, le=1)
    torsion_ratio: float = number(0.0, "traction-torsion ratio T / (F r), r = clot radius",
                                  ge=0, le=100)
    helix: str | None = text(None, "helical tip preset (straight, helix-1 .. helix-5): sets "
                             "the torsion ratio from the rib geometry")
    contact_time: float = quantity("s", "0 s", "profile circuit: when the clot corks the "
                                   "catheter tip (before it, blood flows and the clot is not "
                                   "loaded)", ge=0)

    def __post_init__(self) -> None:
        # gauge (negative) and magnitude (positive) mean the same suction: keep the magnitude
        object.__setattr__(self, "pressure", abs(self.pressure))


@dataclass(frozen=True)
class SolverParameters:
    """Time integration (``[solver]``)."""

    method: str = choice("explicit", ("explicit", "newmark", "quasi-static"),
                         "explicit: the paper's symplectic Euler; newmark: implicit HHT-alpha; "
                         "quasi-static: equilibrium at each instant")
    time_step: float = quantity("ms", "1 ms", "time step (output interval when substepping)",
                                gt=0, le=1000)
    duration: float = quantity("s", "5 s", "simulated time", gt=0, le=3600)
    substep: bool = flag(False, "explicit: split a step above the stability limit into "
                         "stable sub-steps")
    alpha: float = number(-0.1, "HHT-alpha of newmark (0: average acceleration)", ge=-1 / 3,
                          le=0)
    stop_on_extraction: bool = flag(True, "end the run when the clot has slid clear of the "
                                    "contact length")


@dataclass(frozen=True)
class FailureParameters:
    """Fragmentation criterion (``[failure]``)."""

    stress_limit: float = quantity("MPa", "0.4 MPa", "von Mises stress at which the clot "
                                   "fragments (paper: 0.4 MPa)", gt=0, le=100)
    strain_limit: float | None = number(None, "optional engineering strain at which the clot "
                                        "fragments", gt=0, le=20)


SECTIONS: dict[str, type] = {
    "clot": ClotParameters,
    "contact": ContactParameters,
    "suction": SuctionParameters,
    "solver": SolverParameters,
    "failure": FailureParameters,
}


@dataclass(frozen=True)
class Case:
    """A complete, validated simulation case (SI units inside).

    Attributes
    ----------
    name : str
        Label of the case (preset name or file stem).
    clot, contact, suction, solver, failure
        The validated sections.
    materials : tuple of MaterialParameters
        Material laws along the clot, proximal first.
    description : str
        Free text: what the case is, its citation and assumptions.
    base_dir : str or None
        Folder relative paths (the suction table) are resolved against.
    """

    name: str
    clot: ClotParameters
    materials: tuple[MaterialParameters, ...]
    contact: ContactParameters
    suction: SuctionParameters
    solver: SolverParameters
    failure: FailureParameters
    description: str = ""
    base_dir: str | None = None
    circuit: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved case as a TOML-ready mapping in user units."""
        out: dict[str, Any] = {"case": {"name": self.name}}
        if self.description:
            out["case"]["description"] = self.description
        for key in SECTIONS:
            out[key] = section_to_dict(getattr(self, key))
        out["clot"]["material"] = [section_to_dict(m) for m in self.materials]
        if self.circuit is not None:
            out["circuit"] = copy.deepcopy(self.circuit)
        if self.suction.table is not None and self.base_dir is not None:
            out["suction"]["table"] = str((Path(self.base_dir) / self.suction.table).resolve())
        return out

    def to_toml(self) -> str:
        """The fully resolved case as TOML text (re-loadable with :func:`load_case`)."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())


# --------------------------------------------------------------------------------------
# building and validating


def case_from_dict(data: Mapping[str, Any], name: str = "case",
                   base_dir: str | Path | None = None) -> Case:
    """Build and validate a :class:`Case` from a mapping shaped like the TOML file."""
    data = dict(data)
    meta = dict(data.pop("case", {}) or {})
    circuit = data.pop("circuit", None)
    allowed = set(SECTIONS) | {"case", "circuit"}
    for key in data:
        if key not in allowed:
            raise ParameterError(key, data[key], "one of the sections " +
                                 ", ".join(sorted(allowed)), hint="unknown section")
    for key in meta:
        if key not in ("name", "description"):
            raise ParameterError(f"case.{key}", meta[key], "name or description")
    clot_raw = dict(data.get("clot", {}) or {})
    materials_raw = clot_raw.pop("material", None)
    sections = {key: build_section(cls, data.get(key) if key != "clot" else clot_raw, key)
                for key, cls in SECTIONS.items()}
    materials = _build_materials(materials_raw)
    case = Case(name=str(meta.get("name", name)), materials=materials,
                description=str(meta.get("description", "")),
                base_dir=None if base_dir is None else str(base_dir),
                circuit=None if circuit is None else copy.deepcopy(dict(circuit)), **sections)
    return validate_case(case)


def _build_materials(raw: Any) -> tuple[MaterialParameters, ...]:
    if raw is None:
        return (build_section(MaterialParameters, {"youngs_modulus": "100 kPa"},
                              "clot.material"),)
    if isinstance(raw, Mapping):
        return (build_section(MaterialParameters, raw, "clot.material"),)
    if isinstance(raw, Sequence) and not isinstance(raw, str) and len(raw) > 0:
        return tuple(build_section(MaterialParameters, m, f"clot.material[{j}]")
                     for j, m in enumerate(raw))
    raise ParameterError("clot.material", raw, "a table or a non-empty list of tables")


_REQUIRED = {
    "linear": ("youngs_modulus",),
    "table": ("strain", "stress"),
    "specimen": ("force", "displacement", "specimen_length", "specimen_diameter"),
    "mooney-rivlin": ("c10", "c01"),
}


def _validate_material(m: MaterialParameters, path: str) -> None:
    required = _REQUIRED.get(m.model, ())
    if m.model == "paper-spring" and m.stiffness is None and m.force is None:
        required = ("stiffness",)
    for key in required:
        if getattr(m, key) is None:
            raise ParameterError(f"{path}.{key}", None, f"a value (required by model "
                                 f"'{m.model}')")
    if m.model == "mooney-rivlin" and m.c10 + m.c01 <= 0:
        raise ParameterError(f"{path}.c10", m.c10, "C10 + C01 > 0")
    pairs = {"table": ("strain", "stress"), "specimen": ("displacement", "force"),
             "paper-spring": ("displacement", "force")}
    if m.model in pairs:
        xk, yk = pairs[m.model]
        x, y = getattr(m, xk), getattr(m, yk)
        if x is None and y is None:
            return
        if x is None or y is None or len(x) != len(y):
            raise ParameterError(f"{path}.{yk}", y, f"as many values as {path}.{xk} "
                                 f"({0 if x is None else len(x)})")
        if len(x) < 2:
            raise ParameterError(f"{path}.{xk}", x, "at least 2 points")
        if any(b <= a for a, b in zip(x, x[1:], strict=False)):
            raise ParameterError(f"{path}.{xk}", x, "strictly increasing values")
        zero = [j for j, v in enumerate(x) if v == 0.0]
        if zero and abs(y[zero[0]]) > 0:
            raise ParameterError(f"{path}.{yk}", y, f"0 where {xk} is 0 (an unloaded clot "
                                 "carries no force)")
        if min(x) > 0 or max(x) <= 0:
            if min(x) > 0:
                return  # origin added by the material law
            raise ParameterError(f"{path}.{xk}", x, "at least one positive (tensile) value")


def validate_case(case: Case) -> Case:
    """Check the cross-field consistency of a case; returns it unchanged.

    Raises
    ------
    ParameterError
        Naming the field at fault and what would be consistent.
    """
    clot, contact, suction, solver = case.clot, case.contact, case.suction, case.solver
    if contact.length > clot.length:
        raise ParameterError("contact.length", format_quantity(contact.length, "mm"),
                             f"<= clot.length = {format_quantity(clot.length, 'mm')}")
    if contact.model != "bonded" and contact.length <= 0:
        raise ParameterError("contact.length", format_quantity(contact.length, "mm"),
                             "> 0 mm for friction contact (0 only with model 'bonded')")
    if contact.model == "resistive-force" and contact.resistive_force is None:
        raise ParameterError("contact.resistive_force", None,
                             "a force, e.g. '0.01 N' (required by model 'resistive-force')")
    if contact.model == "press-fit" and contact.artery_outer_diameter <= clot.diameter:
        raise ParameterError("contact.artery_outer_diameter",
                             format_quantity(contact.artery_outer_diameter, "mm"),
                             f"> clot.diameter = {format_quantity(clot.diameter, 'mm')}")
    if clot.damping is not None and clot.damping_ratio is not None:
        raise ParameterError("clot.damping_ratio", clot.damping_ratio,
                             "not together with clot.damping (give one of the two)")
    if suction.profile == "circuit":
        if case.circuit is None:
            raise ParameterError("circuit", None, "a [circuit] table (source, lines, tip, "
                                 "blood), required by suction.profile = 'circuit'")
        if solver.method != "explicit":
            raise ParameterError("solver.method", solver.method, "'explicit' with "
                                 "suction.profile = 'circuit' (the coupled circuit is "
                                 "integrated in the explicit solver only)")
        from thrombosim.suction import Circuit

        Circuit.from_mapping(case.circuit, "circuit")  # validates every circuit field
    elif case.circuit is not None:
        raise ParameterError("suction.profile", suction.profile,
                             "'circuit' when the case has a [circuit] table")
    if suction.helix is not None:
        from thrombosim.helix import HELIX_PRESETS

        if suction.helix not in HELIX_PRESETS:
            raise ParameterError("suction.helix", suction.helix,
                                 "one of " + ", ".join(HELIX_PRESETS))
        if suction.torsion_ratio != 0.0:
            raise ParameterError("suction.torsion_ratio", suction.torsion_ratio,
                                 "0 (not set) together with suction.helix, which sets it")
    if suction.profile == "table":
        if suction.table is None:
            raise ParameterError("suction.table", None,
                                 "a CSV path (required by profile 'table')")
        suction_table(case)  # read now: a bad file fails at load, before any run
    if (suction.loaded_area == "catheter-lumen" and suction.catheter_inner_diameter is None
            and suction.profile != "circuit"):
        raise ParameterError("suction.catheter_inner_diameter", None,
                             "a diameter, e.g. '0.068 in' (required by loaded_area "
                             "'catheter-lumen')")
    if solver.time_step > solver.duration:
        raise ParameterError("solver.time_step", format_quantity(solver.time_step, "ms"),
                             f"<= solver.duration = {format_quantity(solver.duration, 's')}")
    n_steps = solver.duration / solver.time_step
    if n_steps > 2e7:
        raise ParameterError("solver.time_step", format_quantity(solver.time_step, "ms"),
                             f">= duration / 2e7 = {solver.duration / 2e7 * 1e3:g} ms",
                             hint="too many output steps")
    _validate_material_layout(case)
    return case


def _validate_material_layout(case: Case) -> None:
    length = case.clot.length
    pos = 0.0
    tol = 1e-9 * length
    for j, m in enumerate(case.materials):
        path = "clot.material" if len(case.materials) == 1 else f"clot.material[{j}]"
        _validate_material(m, path)
        end = length if m.end is None else m.end
        if abs(m.start - pos) > tol:
            raise ParameterError(f"{path}.start", format_quantity(m.start, "mm"),
                                 f"{format_quantity(pos, 'mm')} (materials must cover the clot "
                                 "from the proximal face without gaps or overlaps, in order)")
        if end <= m.start + tol or end > length + tol:
            raise ParameterError(f"{path}.end", format_quantity(end, "mm"),
                                 f"> start ({format_quantity(m.start, 'mm')}) and <= "
                                 f"clot.length ({format_quantity(length, 'mm')})")
        pos = end
    if abs(pos - length) > tol:
        raise ParameterError(f"clot.material[{len(case.materials) - 1}].end",
                             format_quantity(pos, "mm"),
                             f"clot.length = {format_quantity(length, 'mm')} (the last "
                             "material must reach the distal face)")


# --------------------------------------------------------------------------------------
# presets, files and overrides


def preset_names() -> list[str]:
    """Names of the built-in presets (files in ``thrombosim/presets``)."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


def preset_summary(name: str) -> str:
    """First line of a preset's description."""
    with open(PRESET_DIR / f"{name}.toml", "rb") as fh:
        data = tomllib.load(fh)
    return str(data.get("case", {}).get("description", "")).strip().splitlines()[0]


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(str(path), "(file)", "valid TOML", hint=str(exc)) from None


def parse_override(assignment: str) -> tuple[str, Any]:
    """Split ``"suction.pressure=60 kPa"`` into key and value (TOML literal or string)."""
    if "=" not in assignment:
        raise ParameterError("--set", assignment, "section.key=value")
    key, raw = assignment.split("=", 1)
    key, raw = key.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip("'\"")
    return key, value


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any] | Sequence[str]
                    ) -> dict[str, Any]:
    """Return a copy of the raw case mapping with dotted-key overrides applied.

    Parameters
    ----------
    data : dict
        Raw case mapping (as read from TOML).
    overrides : mapping or sequence of str
        ``{"suction.pressure": "60 kPa"}`` or ``["suction.pressure=60 kPa"]``. A key
        ``clot.material.youngs_modulus`` addresses the only material;
        ``clot.material.1.c10`` the second of a list.
    """
    data = copy.deepcopy(data)
    items = (dict(parse_override(s) for s in overrides)
             if not isinstance(overrides, Mapping) else overrides)
    for key, value in items.items():
        parts = key.split(".")
        if len(parts) < 2 or parts[0] not in set(SECTIONS) | {"case", "circuit"}:
            raise ParameterError(key, value, "section.key with a section among " +
                                 ", ".join(sorted(SECTIONS)))
        node: Any = data
        for j, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ParameterError(key, value, f"an index below {len(node)} at '{part}'")
                node = node[int(part)]
                continue
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {}
            if isinstance(nxt, list) and not parts[j + 1].isdigit():
                if len(nxt) != 1:
                    raise ParameterError(key, value, "an index: clot.material.<n>.<key> "
                                         f"(the case has {len(nxt)} materials)")
                nxt = nxt[0]
            node = nxt
        node[parts[-1]] = value
    return data


def load_case(name_or_path: str | Path, overrides: Mapping[str, Any] | Sequence[str] | None
              = None) -> Case:
    """Load a preset by name or a TOML case file, apply overrides and validate.

    Parameters
    ----------
    name_or_path : str or Path
        A preset name (see :func:`preset_names`) or a path to a ``.toml`` case file.
    overrides : mapping or sequence of str, optional
        Dotted-key overrides, e.g. ``{"suction.pressure": "60 kPa", "clot.slices": 20}``.

    Returns
    -------
    Case

    Raises
    ------
    ParameterError
        Unknown preset (the message lists the valid ones), unreadable file, bad value.
    """
    path = Path(name_or_path)
    if str(name_or_path) in preset_names():
        path = PRESET_DIR / f"{name_or_path}.toml"
    elif not path.is_file():
        raise ParameterError("case", str(name_or_path), "a preset name (" +
                             ", ".join(preset_names()) + ") or an existing .toml file")
    data = _read_toml(path)
    if overrides:
        data = apply_overrides(data, overrides)
    return case_from_dict(data, name=path.stem, base_dir=path.parent)


def with_overrides(case: Case, overrides: Mapping[str, Any] | Sequence[str]) -> Case:
    """A new case: ``case`` with dotted-key overrides applied and validated again."""
    data = apply_overrides(case.to_dict(), overrides)
    return case_from_dict(data, name=case.name, base_dir=case.base_dir)


def case_reference() -> list[tuple[str, str, str, str]]:
    """All case-file keys as rows ``(key, default, allowed, description)``."""
    rows = []
    for key, cls in SECTIONS.items():
        rows += reference_rows(cls, key)
        if key == "clot":
            rows += reference_rows(MaterialParameters, "clot.material")
    return rows


def suction_table(case: Case) -> tuple[list[float], list[float]]:
    """Read the suction CSV (time, pressure) of a ``table`` profile, in SI [s], [Pa].

    Values of both signs are not allowed: all gauge (<= 0) or all magnitudes (>= 0).
    """
    import csv

    s = case.suction
    path = Path(s.table)
    if not path.is_absolute() and case.base_dir is not None:
        path = Path(case.base_dir) / path
    if not path.is_file():
        raise ParameterError("suction.table", s.table, "an existing CSV file")
    times, pressures = [], []
    seen_data_or_header = False
    with open(path, newline="") as fh:
        for j, row in enumerate(csv.reader(fh)):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                t, p = float(row[0]), float(row[1])
            except (ValueError, IndexError):
                if not seen_data_or_header:
                    seen_data_or_header = True
                    continue  # header line
                raise ParameterError(f"suction.table line {j + 1}", ",".join(row),
                                     "two numbers: time, pressure") from None
            seen_data_or_header = True
            times.append(parse_quantity(f"{t} {s.table_time_unit}", "s", "suction.table"))
            pressures.append(parse_quantity(f"{p} {s.table_pressure_unit}", "kPa",
                                            "suction.table"))
    if len(times) < 2:
        raise ParameterError("suction.table", s.table, "at least 2 rows (time, pressure)")
    if any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise ParameterError("suction.table", s.table, "strictly increasing times")
    if min(pressures) < 0 < max(pressures):
        raise ParameterError("suction.table", s.table, "pressures of one sign (all gauge "
                             "<= 0 or all magnitudes >= 0)")
    mags = [abs(p) for p in pressures]
    if max(mags) > ATMOSPHERE:
        raise ParameterError("suction.table", s.table, "|pressure| <= 101.325 kPa")
    return times, mags


def field_names() -> list[str]:
    """Every dotted case key (for completion and docs)."""
    return [row[0] for row in case_reference()]

