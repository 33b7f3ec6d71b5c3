"""Command line: ``thrombosim presets | show | run | reference``.

Bad input exits with code 2 and a one-paragraph message naming the field, the value and
what is allowed (no traceback); a solver failure exits with code 3. Other commands
(``fem``, ``compare``, ``cfd``, ...) register themselves through :data:`EXTENSIONS`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
from collections.abc import Callable, Sequence

from thrombosim import __version__
from thrombosim.case.casefile import parse_override
from thrombosim.errors import ExternalToolError, ParameterError, SolverError, StabilityError

# modules whose ``add_parsers(subparsers)`` add commands; optional ones that cannot be
# imported (a missing extra) are skipped
EXTENSIONS: list[str] = ["thrombosim.suction.cli", "thrombosim.fem.cli", "thrombosim.cfd.cli"]


def _add_case_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", nargs="?", help="case file (.toml)")
    p.add_argument("--preset", help="built-in case (see `thrombosim presets`)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE",
                   help='override a field, e.g. --set suction.pressure="60 kPa"')


def load_case_from_args(args: argparse.Namespace):
    """The case named by ``case`` / ``--preset`` with the ``--set`` overrides."""
    from thrombosim.case.casefile import load_case

    if bool(args.case) == bool(args.preset):
        raise ParameterError("case", args.case or args.preset,
                             "exactly one of a case file or --preset NAME")
    return load_case(args.preset or args.case, args.overrides)


def cmd_presets(args: argparse.Namespace) -> int:
    from thrombosim.case.casefile import preset_names, preset_summary

    names = preset_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {preset_summary(name)}")
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from thrombosim.model.chain import derived_quantities

    case = load_case_from_args(args)
    if args.json:
        rows = {label: value for label, value, _ in derived_quantities(case)}
        print(json.dumps({"case": case.to_dict(), "derived": rows}, indent=2))
        return 0
    print(f"# case {case.name}")
    if case.description:
        print("# " + case.description.splitlines()[0])
    print(case.to_toml())
    print("# derived quantities")
    for label, value, unit in derived_quantities(case):
        print(f"#   {label:<52} {value:>12.5g} {unit}")
    return 0


def _progress_bar() -> tuple[Callable[[float], None], Callable[[], None]]:
    from tqdm import tqdm

    bar = tqdm(total=100, unit="%", delay=1.0, file=sys.stderr, leave=False,
               bar_format="{l_bar}{bar}| {elapsed}<{remaining}")
    state = {"last": 0}

    def update(fraction: float) -> None:
        pct = int(100 * fraction)
        if pct > state["last"]:
            bar.update(pct - state["last"])
            state["last"] = pct

    return update, bar.close


def cmd_run(args: argparse.Namespace) -> int:
    from thrombosim.output.files import write_results
    from thrombosim.simulation import simulate

    case = load_case_from_args(args)
    update, close = _progress_bar()
    try:
        result = simulate(case, progress=update)
    finally:
        close()
    s = result.summary
    if args.output:
        write_results(result, args.output, figures=not args.no_figures)
    print(f"{case.name}: {s['status']}, solver {s['solver']}, step {s['time_step_s']:.3g} s "
          f"(stable limit {s['stable_time_step_s']:.3g} s), {s['steps_taken']} steps")
    sf = "inf" if s["safety_factor"] is None else f"{s['safety_factor']:.3g}"
    print(f"  max von Mises stress {s['max_von_mises_stress_kPa']:.4g} kPa "
          f"(slice {s['max_von_mises_slice']}, t = {s['max_von_mises_time_s']:.4g} s), "
          f"safety factor {sf}")
    print(f"  max elongation {s['max_elongation_mm']:.4g} mm, "
          f"final {s['final_elongation_mm']:.4g} mm")
    res = s["resistive_force_N"]
    print(f"  peak suction force {s['peak_suction_force_N']:.4g} N, resistive force "
          f"{'bonded' if res is None else f'{res:.4g} N'}")
    ext = (f"extracted at t = {s['extraction_time_s']:.4g} s" if s["extracted"]
           else "not extracted")
    frag = (f"fragmentation at t = {s['fragmentation_time_s']:.4g} s in slice "
            f"{s['fragmentation_slice']}" if s["fragmentation"] else "no fragmentation")
    print(f"  {ext}; {frag}")
    for note in s["notes"]:
        print(f"  note: {note}")
    for w in s["warnings"]:
        print(f"  warning: {w}")
    if args.output:
        print(f"  results written to {args.output}/")
    return 0


def cmd_fig13(args: argparse.Namespace) -> int:
    from thrombosim.sweep import HELIX_ORDER, figure13, write_figure13

    overrides = dict(parse_override(o) for o in args.overrides)
    update, close = _progress_bar()
    try:
        rows = figure13(args.presets, HELIX_ORDER, overrides, progress=update)
    finally:
        close()
    write_figure13(rows, args.output)
    width = max(len(r["helix"]) for r in rows)
    for preset in dict.fromkeys(r["preset"] for r in rows):
        print(f"{preset}: max von Mises stress [kPa] by tip (torsion ratio T/(F r))")
        for r in (r for r in rows if r["preset"] == preset):
            print(f"  {r['helix']:<{width}}  {r['max_von_mises_stress_kPa']:9.4g}  "
                  f"({r['torsion_ratio']:.3f})")
    print(f"written: {args.output}/figure13.csv, {args.output}/figure13.png")
    return 0


def cmd_reference(args: argparse.Namespace) -> int:
    from thrombosim.case.casefile import case_reference

    print("| key | default | allowed | meaning |")
    print("|---|---|---|---|")
    for key, default, allowed, doc in case_reference():
        print(f"| `{key}` | {default} | {allowed} | {doc} |")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``thrombosim``."""
    parser = argparse.ArgumentParser(
        prog="thrombosim",
        description="Simulate a blood clot under aspiration: extraction, elongation, stress, "
                    "fragmentation risk.")
    parser.add_argument("--version", action="version", version=f"thrombosim {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log details")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("presets", help="list the built-in cases").set_defaults(func=cmd_presets)
    p = sub.add_parser("show", help="print a case with its derived quantities")
    _add_case_arguments(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_show)
    p = sub.add_parser("run", help="simulate a case and write results")
    _add_case_arguments(p)
    p.add_argument("-o", "--output", help="folder for results.nc, results.csv, summary.json, "
                                          "case.toml and figures")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=cmd_run)
    sub.add_parser("reference", help="print the case-file reference (Markdown)"
                   ).set_defaults(func=cmd_reference)
    p = sub.add_parser("fig13", help="the paper's Figure 13: max stress of the 10 and 30 mm "
                                     "clots for each helical tip (CSV and bar chart)")
    p.add_argument("-o", "--output", default="figure13", help="output folder")
    p.add_argument("--presets", nargs="+", default=["paper-10mm", "paper-30mm"])
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override a field of every case")
    p.set_defaults(func=cmd_fig13)
    for name in EXTENSIONS:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        module.add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``thrombosim`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.ERROR,
                        format="%(levelname)s %(name)s: %(message)s")
    func = getattr(args, "func", None) or args.handler
    try:
        return int(func(args) or 0)
    except (ParameterError, StabilityError) as exc:
        print(f"thrombosim: error: {exc}", file=sys.stderr)
        return 2
    except ExternalToolError as exc:
        print(f"thrombosim: error: {exc}", file=sys.stderr)
        return 4
    except SolverError as exc:
        print(f"thrombosim: solver failed: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
