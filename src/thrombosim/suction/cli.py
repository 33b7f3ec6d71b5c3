"""Command-line entry points of the suction circuit and the helix torque models.

Wired into ``thrombosim.cli`` by the lead through :func:`add_parser` (``circuit``) and
:func:`add_helix_parser` (``helix``); each registers its handler as ``handler``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from thrombosim.case.units import parse_quantity
from thrombosim.suction.devices import LINES, SOURCES, make_circuit
from thrombosim.suction.simulate import simulate_circuit


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``circuit``: face suction, flow and aspirated volume of a device circuit."""
    p = subparsers.add_parser(
        "circuit", help="aspiration circuit response (pump -> tubing -> catheter -> clot face)",
        description="Simulate the aspiration circuit alone: suction at the clot face, flow, "
                    "aspirated volume and time to 90 %% of the source vacuum. Prints a JSON "
                    "summary.")
    p.add_argument("--source", default="penumbra-pump", choices=sorted(SOURCES))
    p.add_argument("--catheter", default="catheter-0.068in",
                   choices=sorted(n for n in LINES if n.startswith("catheter")))
    p.add_argument("--tubing", default="tubing-standard",
                   help="tubing preset or 'none' (default tubing-standard)")
    p.add_argument("--contact", default="0 s",
                   help="time the clot corks the tip, e.g. '2 s'; 'never' for an open tip")
    p.add_argument("--duration", default="10 s", help="simulated time (default 10 s)")
    p.add_argument("--dt", default="1 ms", help="output step (default 1 ms)")
    p.add_argument("--csv", help="write time, face suction, flow, volume to this CSV")
    p.add_argument("--suction-table",
                   help="write the face suction as a [suction] profile table (CSV: time [s], "
                        "pressure [kPa]) for a case file's profile = 'table'")
    p.add_argument("--plot", help="write a PNG plot to this path")
    p.add_argument("--describe", action="store_true", help="also print the bond graph")
    p.set_defaults(handler=cmd_circuit)
    return p


def cmd_circuit(args: argparse.Namespace) -> int:
    """Handler of ``thrombosim circuit``."""
    tubing = None if args.tubing.lower() == "none" else args.tubing
    circuit = make_circuit(args.source, args.catheter, tubing)
    duration = parse_quantity(args.duration, "s", "--duration")
    dt = parse_quantity(args.dt, "s", "--dt")
    contact = math.inf if args.contact.lower() == "never" else parse_quantity(
        args.contact, "s", "--contact")
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    if math.isfinite(contact) and 0 < contact < duration:
        t = np.union1d(t, [contact])
    result = simulate_circuit(circuit, t, contact_time=contact)
    if args.describe:
        print(circuit.describe())
    summary = {"source": args.source, "catheter": args.catheter, "tubing": tubing,
               **result.summary()}
    print(json.dumps(summary, indent=2))
    if args.csv:
        _write_atomic(Path(args.csv), lambda f: _write_csv(f, result))
    if args.suction_table:
        _write_atomic(Path(args.suction_table), lambda f: write_suction_table(f, result))
    if args.plot:
        _save_plot(Path(args.plot), result)
    return 0


def write_suction_table(handle: Any, result: Any) -> None:
    """Face suction as the core's profile table: header, then time [s], pressure [kPa]."""
    w = csv.writer(handle)
    w.writerow(["time", "pressure"])
    for t, s in zip(result.time, result.face_suction, strict=True):
        w.writerow([f"{t:.9g}", f"{s / 1e3:.9g}"])


def _write_csv(handle: Any, result: Any) -> None:
    w = csv.writer(handle)
    w.writerow(["time_s", "face_suction_Pa", "flow_m3s", "aspirated_volume_m3",
                "source_suction_Pa", "face_force_N"])
    for row in zip(result.time, result.face_suction, result.flow, result.aspirated_volume,
                   result.source_suction, result.face_force, strict=True):
        w.writerow([f"{v:.9g}" for v in row])


def _write_atomic(path: Path, write: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def _save_plot(path: Path, result: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from thrombosim.suction.plots import plot_circuit

    axes = plot_circuit(result)
    fig = axes[0].figure
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)


def add_helix_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``helix``: torque and traction-torsion ratio of the helix presets."""
    p = subparsers.add_parser(
        "helix", help="torque of the helical-tip presets (engagement and swirl)",
        description="For each helix preset: lead angle, engagement torque and ratio "
                    "T/(F R) at the given suction force, and swirl torque at the given flow.")
    p.add_argument("--force", default="0.2 N", help="axial suction force (default 0.2 N)")
    p.add_argument("--flow", default="2 mL/s", help="flow for the swirl torque (default 2 mL/s)")
    p.add_argument("--friction", type=float, default=None,
                   help="clot-rib friction coefficient (default 0.15)")
    p.set_defaults(handler=cmd_helix)
    return p


def cmd_helix(args: argparse.Namespace) -> int:
    """Handler of ``thrombosim helix``: prints one JSON object per preset."""
    from thrombosim import helix

    force = parse_quantity(args.force, "N", "--force")
    flow = parse_quantity(args.flow, "mL/s", "--flow")
    mu = helix.RIB_FRICTION if args.friction is None else args.friction
    rows = {}
    for name in helix.HELIX_PRESETS:
        g = helix.helix_preset(name)
        s = helix.torque_summary(g, force, flow, mu)
        rows[name] = {"rib_height_mm": g.rib_height * 1e3, "pitch_mm": g.pitch * 1e3,
                      "lead_angle_deg": round(s["lead_angle_deg"], 2),
                      "torsion_ratio": round(s["torsion_ratio"], 4),
                      "engagement_torque_uNm": s["engagement_torque_Nm"] * 1e6,
                      "swirl_torque_nNm": s["swirl_torque_Nm"] * 1e9}
    json.dump(rows, sys.stdout, indent=2)
    print()
    return 0


def add_parsers(subparsers: Any) -> None:
    """Add the ``circuit`` and ``helix`` commands to the ``thrombosim`` command line."""
    add_parser(subparsers)
    add_helix_parser(subparsers)


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m thrombosim.suction.cli circuit ...``)."""
    parser = argparse.ArgumentParser(prog="thrombosim")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    add_helix_parser(sub)
    args = parser.parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
