"""Command line of the FEM check: ``thrombosim fem`` and ``thrombosim compare``.

Registered by :func:`add_parsers` (the ``thrombosim.cli.EXTENSIONS`` hook), or one by one
with :func:`add_fem_parser` and :func:`add_compare_parser`.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def add_fem_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``thrombosim fem``: run the FEM check of a case with gmsh + CalculiX."""
    p = subparsers.add_parser(
        "fem", help="FEM check of a case with gmsh + CalculiX (bonded / contact / dynamic)",
        description="Mesh the clot (and artery) with 10-node tetrahedra, run CalculiX and "
                    "write summary.json, history.csv, axis_stress.csv, clot.vtu and "
                    "case.toml into the output folder.")
    p.add_argument("case", nargs="?", help="case file (.toml)")
    p.add_argument("--preset", help="built-in case (see `thrombosim presets`)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override a case field")
    p.add_argument("--stage", default="bonded", help="bonded, contact or dynamic")
    p.add_argument("--mesh", default="medium", help="coarse, medium or fine")
    p.add_argument("--element-size", help='clot element size, e.g. "0.4 mm"')
    p.add_argument("--artery-element-size", help='artery element size, e.g. "1 mm"')
    p.add_argument("--material", default="case",
                   help="case, paper-kPa or paper-MPa (the paper's A = 4, B = 2.5)")
    p.add_argument("--load-scale", type=float, default=1.0, help="factor on the load")
    p.add_argument("--max-increment", type=float, default=0.1,
                   help="largest increment as a fraction of the step")
    p.add_argument("--output-points", type=int, default=10, help="output times")
    p.add_argument("--slide-distance", default="0.5 mm",
                   help='contact stages: pull the proximal face this far ("0 mm": apply the '
                        "case's suction force instead)")
    p.add_argument("--threads", type=int, default=2, help="threads for ccx and gmsh")
    p.add_argument("--timeout", default="600 s", help='ccx wall-clock limit, e.g. "15 min"')
    p.add_argument("-o", "--output", required=True, help="result folder (created whole)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing folder")
    p.add_argument("--compare", action="store_true", help="also run `compare` on the result")
    p.set_defaults(func=cmd_fem)
    return p


def add_compare_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``thrombosim compare``: chain vs FEM vs paper table of a FEM result folder."""
    p = subparsers.add_parser(
        "compare", help="chain vs FEM vs paper on a `thrombosim fem` result folder")
    p.add_argument("fem_dir", help="folder written by `thrombosim fem`")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=cmd_compare)
    return p


def add_parsers(subparsers: Any) -> None:
    """Register both commands (hook of ``thrombosim.cli.EXTENSIONS``)."""
    add_fem_parser(subparsers)
    add_compare_parser(subparsers)


def _setup_from_args(args: argparse.Namespace):
    from thrombosim.fem.options import FemSetup

    data = {"stage": args.stage, "mesh": args.mesh, "material": args.material,
            "load_scale": args.load_scale, "max_increment": args.max_increment,
            "initial_increment": min(0.05, args.max_increment),
            "output_points": args.output_points, "threads": args.threads,
            "slide_distance": args.slide_distance,
            "timeout": args.timeout}
    if args.element_size:
        data["element_size"] = args.element_size
    if args.artery_element_size:
        data["artery_element_size"] = args.artery_element_size
    return FemSetup.from_mapping(data)


def cmd_fem(args: argparse.Namespace) -> int:
    """Handler of ``thrombosim fem``."""
    from pathlib import Path

    from thrombosim.cli import load_case_from_args
    from thrombosim.errors import ParameterError
    from thrombosim.fem.pipeline import run_fem

    if Path(args.output).exists() and not args.overwrite:
        raise ParameterError("--output", args.output, "a folder that does not exist yet",
                             hint="or add --overwrite")
    case = load_case_from_args(args)
    setup = _setup_from_args(args)
    result = run_fem(case, setup, args.output, overwrite=args.overwrite)
    s = result.summary
    print(f"{case.name}: FEM {s['stage']} ({s['hold']}), {s['nodes']} nodes, "
          f"{s['elements']} C3D10, mesh {s['mesh_time_s']:.1f} s, ccx {s['ccx_time_s']:.1f} s "
          f"on {s['threads']} threads, {s['increments']} increments")
    print(f"  load {s['final_force_N']:.4g} N: elongation {s['final_elongation_mm']:.4g} mm, "
          f"max von Mises {s['max_von_mises_stress_kPa']:.4g} kPa "
          f"({s['max_von_mises_free_kPa'] or float('nan'):.4g} kPa away from the held edge)")
    if s["max_contact_pressure_kPa"] is not None:
        print(f"  max contact pressure {s['max_contact_pressure_kPa']:.4g} kPa")
    if "max_pull_force_N" in s:
        print(f"  pulled {s['pull_mm']:.3g} mm: largest sliding force "
              f"{s['max_pull_force_N']:.4g} N (Lame, chain: "
              f"{s.get('lame_resistive_force_N', float('nan')):.4g} N)")
    print(f"  results written to {args.output}/")
    if args.compare:
        args.fem_dir, args.json, args.no_figures = args.output, False, False
        return cmd_compare(args)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Handler of ``thrombosim compare``."""
    from thrombosim.fem.compare import compare_run, format_table

    comparison = compare_run(args.fem_dir)
    if not args.no_figures and comparison["stage"] == "bonded":
        from thrombosim.fem.plots import save_comparison_figures

        save_comparison_figures(comparison, args.fem_dir)
    if args.json:
        print(json.dumps(comparison, indent=2))
        return 0
    print(format_table(comparison))
    for key, note in comparison["notes"].items():
        print(f"  note ({key}): {note}")
    print(f"  written {args.fem_dir}/comparison.json, comparison.csv")
    return 0
