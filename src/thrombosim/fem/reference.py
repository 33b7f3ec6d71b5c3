"""Reference data of the slow FEM runs: mesh convergence of the bonded stage vs the chain.

Run as ``python -m thrombosim.fem.reference bonded-convergence [--length 10mm]`` (the
exact command is stored in each output file). It runs the bonded stage of the paper's
clot (3 mm, contact length 6 mm, 30 kPa on the clot face, Mooney-Rivlin read as kPa) on
the coarse, medium and fine meshes, the like-for-like chain once, and writes
``data/fem_reference/bonded-convergence-<L>mm.json``.
"""

from __future__ import annotations

import argparse
import platform
import shutil
import sys
import time
from pathlib import Path

REFERENCE_DIR = Path(__file__).resolve().parent.parent / "data" / "fem_reference"


def paper_case(length: str = "10 mm", contact_length: str = "6 mm", pressure: str = "30 kPa"):
    """The paper's clot as a self-contained case (independent of the presets).

    Parameters
    ----------
    length : str
        Clot length, e.g. ``"10 mm"``.
    contact_length : str
        Bonded distal length, e.g. ``"6 mm"``.
    pressure : str
        Peak suction, e.g. ``"30 kPa"``.

    Returns
    -------
    Case
        The validated case (Mooney-Rivlin clot, bonded contact, quasi-static ramp).
    """
    from thrombosim.case.casefile import case_from_dict

    return case_from_dict({
        "case": {"name": f"paper-{length.replace(' ', '')}-bonded",
                 "description": "the paper's clot for the FEM check"},
        "clot": {"length": length, "diameter": "3 mm", "slices": 40, "poisson_ratio": 0.49,
                 "material": {"model": "mooney-rivlin", "c10": "4 kPa", "c01": "2.5 kPa"}},
        "contact": {"model": "bonded", "length": contact_length},
        "suction": {"pressure": pressure, "profile": "ramp", "rise_time": "0.5 s"},
        "solver": {"method": "quasi-static", "time_step": "5 ms", "duration": "0.5 s"},
    })


def bonded_convergence(length: str = "10 mm", levels: tuple[str, ...] = ("coarse", "medium",
                                                                          "fine"),
                       threads: int = 2) -> dict:
    """Bonded FEM at several mesh levels and the chain, on :func:`paper_case`.

    Parameters
    ----------
    length : str
        Clot length, e.g. ``"10 mm"``.
    levels : tuple of str
        Mesh levels to run (``coarse``, ``medium``, ``fine``).
    threads : int
        Threads of gmsh and CalculiX.

    Returns
    -------
    dict
        Per level: nodes, elements, ccx time, elongation and stresses with their relative
        difference to the chain; the chain's values.
    """
    from thrombosim import simulate
    from thrombosim.fem.case_model import like_for_like_case
    from thrombosim.fem.compare import chain_at_fem_loads
    from thrombosim.fem.options import FemSetup
    from thrombosim.fem.pipeline import run_fem

    case = paper_case(length)
    rows = []
    chain = None
    for level in levels:
        setup = FemSetup(mesh=level, material="case", threads=threads, timeout=1800.0)
        t0 = time.perf_counter()
        res = run_fem(case, setup)
        wall = time.perf_counter() - t0
        s = res.summary
        forces = res.history.load_factor * res.model.force
        if chain is None:
            chain = chain_at_fem_loads(case, setup, forces)
        el_c, vm_c = chain["elongation"][-1] * 1e3, chain["von_mises"][-1] / 1e3
        rows.append({
            "mesh": level, "element_size_mm": s["element_size_mm"], "nodes": s["nodes"],
            "elements": s["elements"], "ccx_time_s": round(s["ccx_time_s"], 2),
            "total_time_s": round(wall, 2), "increments": s["increments"],
            "elongation_mm": s["final_elongation_mm"],
            "max_von_mises_free_kPa": s["max_von_mises_free_kPa"],
            "max_von_mises_kPa": s["max_von_mises_stress_kPa"],
            "mid_free_axial_stress_kPa": s["mid_free_axial_stress_kPa"],
            "elongation_vs_chain": s["final_elongation_mm"] / el_c - 1,
            "von_mises_free_vs_chain": s["max_von_mises_free_kPa"] / vm_c - 1,
        })
    chain_case = like_for_like_case(case, FemSetup(material="case"))
    summary = simulate(chain_case).summary
    return {
        "case": case.to_dict(), "peak_force_N": float(res.model.force),
        "chain": {"slices": chain["slices"], "elongation_mm": el_c, "von_mises_kPa": vm_c,
                  "summary_max_elongation_mm": summary["max_elongation_mm"]},
        "fem": rows,
        "machine": {"cpu_count_used": threads, "platform": platform.platform()},
    }


def contact_slide(out_dir: Path, length: str = "10 mm", mesh: str = "coarse",
                  threads: int = 2) -> dict:
    """Contact stage of :func:`paper_case` (press fit 0.04 mm, mu 0.4): pull the clot out.

    Writes the full result folder of :func:`~thrombosim.fem.pipeline.run_fem` (without
    the bulky ccx/ files and VTU) and the comparison with the chain's Lame resistive
    force into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        Result folder to write (replaced if it exists).
    length : str
        Clot length, e.g. ``"10 mm"``.
    mesh : str
        Mesh level (``coarse``, ``medium``, ``fine``).
    threads : int
        Threads of gmsh and CalculiX.

    Returns
    -------
    dict
        The comparison of :func:`thrombosim.fem.compare.compare_run` (sliding force [N]
        against the chain's Lame resistive force).
    """
    from thrombosim.case.casefile import with_overrides
    from thrombosim.fem.compare import compare_run, write_comparison
    from thrombosim.fem.options import FemSetup
    from thrombosim.fem.pipeline import run_fem

    case = with_overrides(paper_case(length), {"contact.model": "press-fit"})
    setup = FemSetup.from_mapping({
        "stage": "contact", "mesh": mesh, "initial_increment": 0.05, "max_increment": 0.05,
        "output_points": 10, "threads": threads, "timeout": "60 min"})
    tmp = out_dir.parent / f".{out_dir.name}.run"
    if tmp.exists():
        shutil.rmtree(tmp)
    run_fem(case, setup, tmp)
    comparison = compare_run(tmp)
    comparison["fem_dir"] = out_dir.name  # a name, never a path of this machine
    write_comparison(comparison, tmp)
    shutil.rmtree(tmp / "ccx")
    (tmp / "clot.vtu").unlink()
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.replace(out_dir)
    return comparison


def main(argv: list[str] | None = None) -> int:
    """Command line of the reference generator (see module docstring)."""
    from thrombosim.cli_common import dumps

    p = argparse.ArgumentParser(prog="python -m thrombosim.fem.reference")
    p.add_argument("what", choices=["bonded-convergence", "contact-slide"])
    p.add_argument("--mesh", default="coarse", help="contact-slide: mesh level")
    p.add_argument("--length", default="10 mm")
    p.add_argument("--levels", default="coarse,medium,fine")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default=str(REFERENCE_DIR))
    args = p.parse_args(argv)
    command = "python -m thrombosim.fem.reference " + " ".join(
        f'"{a}"' if " " in a else a for a in (argv if argv is not None else sys.argv[1:]))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.what == "contact-slide":
        folder = out / f"contact-slide-{args.length.replace(' ', '')}"
        contact_slide(folder, args.length, args.mesh, args.threads)
        (folder / "COMMAND").write_text(command + "\n")
        return 0
    data = bonded_convergence(args.length, tuple(args.levels.split(",")), args.threads)
    data["command"] = command
    name = f"bonded-convergence-{args.length.replace(' ', '')}.json"
    tmp = out / f".{name}.tmp"
    tmp.write_text(dumps(data) + "\n")
    tmp.replace(out / name)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
