"""Command-line entry points of the tip CFD: ``thrombosim cfd`` and ``thrombosim cfd-sweep``.

:mod:`thrombosim.cli` wires them in through its ``EXTENSIONS`` list, which calls
:func:`add_parsers`; the two sub-parsers can also be added one by one with
:func:`add_cfd_parser` and :func:`add_cfd_sweep_parser`. Each sets ``func`` (and ``handler``)
on its sub-parser.
"""

from __future__ import annotations

import argparse
import json
import logging
import shlex
import sys
from typing import Any

from thrombosim.case.units import parse_quantity
from thrombosim.cfd.options import RESOLUTIONS, CfdSetup
from thrombosim.errors import ParameterError
from thrombosim.helix import HelixGeometry

log = logging.getLogger(__name__)

_GEOMETRY_OPTS = {
    "inner_diameter": ("--inner-diameter", "lumen diameter, e.g. '2 mm'"),
    "rib_height": ("--rib-height", "rib height, e.g. '0.3 mm' (0 mm: straight tube)"),
    "pitch": ("--pitch", "axial advance per turn, e.g. '5 mm'"),
    "rib_width": ("--rib-width", "axial rib width, e.g. '0.3 mm'"),
    "starts": ("--starts", "number of rib starts"),
    "rib_length": ("--rib-length", "ribbed length, e.g. '10 mm'"),
}
_SETUP_OPTS = {
    "flow_rate": ("--flow", "flow rate, e.g. '2 mL/s' (from the suction-system model)"),
    "density": ("--density", "blood density, e.g. '1060 kg/m^3'"),
    "viscosity": ("--viscosity", "blood viscosity, e.g. '3.5 mPa*s'"),
    "inlet_profile": ("--profile", "inlet profile: parabolic or uniform"),
    "inlet_length": ("--inlet-length", "plain length before the rib, e.g. '0 mm'"),
    "outlet_length": ("--outlet-length", "plain length after the rib, e.g. '5 mm'"),
    "resolution": ("--resolution", "mesh level: " + ", ".join(RESOLUTIONS)),
    "cells_around": ("--cells-around", "cells around the circumference (overrides level)"),
    "max_iterations": ("--max-iterations", "maximum SIMPLE iterations"),
    "torque_tolerance": ("--torque-tolerance", "relative torque change that stops the run"),
    "timeout": ("--timeout", "solver wall-clock limit, e.g. '600 s'"),
}
_INTS = {"starts", "cells_around", "max_iterations"}
_FLOATS = {"torque_tolerance"}


def _add_common(p: argparse.ArgumentParser, skip: tuple[str, ...] = ()) -> None:
    p.add_argument("--helix", help="helix preset name (e.g. helix-3); options below override it")
    for key, (flag, text) in {**_GEOMETRY_OPTS, **_SETUP_OPTS}.items():
        if key in skip:
            continue
        typ = int if key in _INTS else float if key in _FLOATS else str
        p.add_argument(flag, dest=key, type=typ, help=text)


def add_cfd_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``cfd``: mesh, solve and read one tip (needs gmsh and OpenFOAM)."""
    p = subparsers.add_parser("cfd", help="CFD of a (helical) catheter tip with OpenFOAM",
                              description="Mesh (gmsh), solve (OpenFOAM simpleFoam, laminar "
                              "steady) and read a catheter tip: pressure drop, swirl, torque.")
    _add_common(p)
    p.add_argument("-o", "--output", required=True, help="result folder (replaced)")
    p.add_argument("--no-case", action="store_true", help="do not keep the OpenFOAM case")
    p.set_defaults(func=cmd_cfd, handler=cmd_cfd)
    return p


def add_cfd_sweep_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``cfd-sweep``: the calibration table and fit of the helix torque."""
    p = subparsers.add_parser("cfd-sweep", help="helix torque calibration sweep (CFD)",
                              description="Run the tip CFD over rib heights, pitches and flow "
                              "rates; write the table and the power-law torque fit.")
    _add_common(p, skip=("rib_height", "pitch", "flow_rate"))
    p.add_argument("--heights", nargs="+", required=True, help="rib heights, e.g. 0.1mm 0.2mm")
    p.add_argument("--pitches", nargs="+", required=True, help="pitches, e.g. 3mm 5mm")
    p.add_argument("--flows", nargs="+", required=True, help="flow rates, e.g. 1mL/s 2mL/s")
    p.add_argument("-o", "--output", required=True, help="output folder (replaced)")
    p.set_defaults(func=cmd_cfd_sweep, handler=cmd_cfd_sweep)
    return p


def add_parsers(subparsers: Any) -> None:
    """Register ``cfd`` and ``cfd-sweep`` (the ``EXTENSIONS`` hook of :mod:`thrombosim.cli`)."""
    add_cfd_parser(subparsers)
    add_cfd_sweep_parser(subparsers)


def _preset(name: str) -> HelixGeometry:
    from thrombosim import helix

    for attr in ("helix_preset", "get_preset", "load_preset", "preset"):
        fn = getattr(helix, attr, None)
        if callable(fn):
            return fn(name)
    table = getattr(helix, "HELIX_PRESETS", None) or getattr(helix, "PRESETS", None)
    if isinstance(table, dict):
        if name not in table:
            raise ParameterError("helix", name, "one of " + ", ".join(sorted(table)))
        value = table[name]
        return value if isinstance(value, HelixGeometry) else HelixGeometry.from_mapping(value)
    raise ParameterError("helix", name, "explicit geometry options (no helix presets defined "
                         "in thrombosim.helix yet)")


def _geometry(args: argparse.Namespace) -> HelixGeometry:
    from dataclasses import replace

    base = _preset(args.helix) if args.helix else HelixGeometry()
    changes = {}
    for key in _GEOMETRY_OPTS:
        value = getattr(args, key, None)
        if value is None:
            continue
        changes[key] = value if key == "starts" else parse_quantity(value, "mm", f"helix.{key}")
    if not changes:
        return base
    return replace(base, **changes)


def _setup(args: argparse.Namespace) -> CfdSetup:
    data = {k: getattr(args, k) for k in _SETUP_OPTS if getattr(args, k, None) is not None}
    return CfdSetup.from_mapping(data)


def _quantities(values: list[str], unit: str, name: str) -> list[float]:
    return [parse_quantity(v, unit, f"{name}[{i}]") for i, v in enumerate(values)]


def cmd_cfd(args: argparse.Namespace) -> int:
    """Handler of ``thrombosim cfd``: prints the summary as JSON."""
    from thrombosim.cfd.pipeline import run_tip_cfd

    result = run_tip_cfd(_geometry(args), _setup(args), args.output,
                         keep_case=not args.no_case)
    json.dump(result.summary, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def cmd_cfd_sweep(args: argparse.Namespace) -> int:
    """Handler of ``thrombosim cfd-sweep``: prints the fit as JSON."""
    from thrombosim.cfd.sweep import run_sweep

    command = "thrombosim " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    if "cfd-sweep" not in command:  # called from Python, not the command line
        command = ""
    _, fit = run_sweep(_geometry(args), _setup(args),
                       _quantities(args.heights, "mm", "heights"),
                       _quantities(args.pitches, "mm", "pitches"),
                       _quantities(args.flows, "mL/s", "flows"), args.output, command=command)
    json.dump(fit.as_dict(), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone runner (``python -m thrombosim.cfd.cli``) until the main CLI wires it."""
    parser = argparse.ArgumentParser(prog="thrombosim")
    sub = parser.add_subparsers(dest="command", required=True)
    add_cfd_parser(sub)
    add_cfd_sweep_parser(sub)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    return args.handler(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
