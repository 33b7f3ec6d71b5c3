"""Chain model vs FEM vs the paper's reported values, on the same case.

:func:`compare_run` reads a FEM result folder (written by
:func:`~thrombosim.fem.pipeline.run_fem`), runs the chain model on the like-for-like
case (:func:`~thrombosim.fem.case_model.like_for_like_case`: bonded over the same
length, the FEM's Mooney-Rivlin law, incompressible section, quasi-static) through
:func:`thrombosim.simulate`, and tabulates elongation and stresses at the FEM's peak load
with relative differences, next to the paper's Figure 14 values. :func:`write_comparison`
writes the table (``comparison.json``, ``comparison.csv``) into a folder.
"""

from __future__ import annotations

import csv
import json
import logging
from dataclasses import replace
from pathlib import Path

import numpy as np

from thrombosim.cli_common import dumps
from thrombosim.errors import ParameterError
from thrombosim.fem.case_model import like_for_like_case
from thrombosim.fem.options import FemSetup
from thrombosim.output.policy import result_command

log = logging.getLogger(__name__)

#: The paper's Figure 14 / Results text: clot length [m] -> reported values.
PAPER_REPORTED = {
    0.010: {"chain_stress_kPa": 19.0, "fem_stress_kPa": 17.0, "elongation_mm": 1.68},
    0.030: {"chain_stress_kPa": 27.0, "fem_stress_kPa": 22.0, "elongation_mm": 3.22},
}

EXPLANATIONS = {
    "elongation": (
        "FEM: proximal face centre minus distal face centre; the held length is tied at its "
        "lateral surface only, so its core still stretches a little and the clamped edge "
        "locks the lateral contraction nearby (both shift the FEM a few per cent from the "
        "chain's clamped free length L - L_c)."),
    "stress_free": (
        "Largest element-mean von Mises stress at least one radius from the bonded edge: "
        "uniaxial there, so it should match the chain's Cauchy stress F lambda / A0 "
        "(incompressible section)."),
    "stress_max": (
        "Largest von Mises stress anywhere: includes the stress concentration at the edge "
        "of the bonded zone (a singularity of the tie; grows with mesh refinement), which "
        "a 1D chain cannot have."),
    "stress_mid": (
        "Axial Cauchy stress near the axis at mid free length: the section reduction of the "
        "stretched clot (area A0 / lambda) raises it above F / A0."),
    "paper": (
        "The paper's values (Fig. 14) come from its own chain (per-spring stiffness) and "
        "SolidWorks FEM with unit-less Mooney-Rivlin constants A = 4, B = 2.5; they are "
        "shown for reference and are not expected to match unless the same reading of A, B "
        "and the same load and free length are used."),
}


def _rel(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return (a - b) / abs(b)


def chain_at_fem_loads(case, setup: FemSetup, forces: np.ndarray) -> dict[str, np.ndarray]:
    """Run the like-for-like chain and sample it at the FEM's load levels.

    Parameters
    ----------
    case : Case
        The case of the FEM run.
    setup : FemSetup
        Its FEM options (``material``, ``load_scale``).
    forces : ndarray
        FEM load levels [N].

    Returns
    -------
    dict
        ``elongation`` [m], ``von_mises`` (largest over slices) [Pa], ``slices``.
    """
    import thrombosim

    chain_case = like_for_like_case(case, setup)
    if setup.load_scale != 1.0:
        chain_case = replace(chain_case, suction=replace(
            chain_case.suction, pressure=chain_case.suction.pressure * setup.load_scale))
    result = thrombosim.simulate(chain_case)
    ds = result.dataset
    load = np.asarray(ds["load_force"].values)
    elong = np.asarray(ds["clot_elongation"].values)
    vm = np.asarray(ds["von_mises_stress"].values).max(axis=1)
    order = np.argsort(load, kind="stable")
    load, elong, vm = load[order], elong[order], vm[order]
    load, keep = np.unique(load, return_index=True)
    return {"elongation": np.interp(forces, load, elong[keep]),
            "von_mises": np.interp(forces, load, vm[keep]),
            "slices": chain_case.clot.slices, "chain_case": chain_case.name}


#: Keys of ``summary.json`` that :func:`compare_run` reads, per stage.
_SUMMARY_KEYS = ("stage", "element_size_mm", "nodes", "elements", "ccx_time_s")
_BONDED_KEYS = ("max_von_mises_free_kPa", "max_von_mises_stress_kPa",
                "mid_free_axial_stress_kPa")
_HISTORY_COLUMNS = ("force_N", "elongation_mm", "max_von_mises_free_kPa")


def _not_a_result(fem_dir: str | Path, hint: str) -> ParameterError:
    return ParameterError("fem_dir", str(fem_dir), "a folder written by `thrombosim fem`",
                          hint=hint)


def read_fem_dir(fem_dir: str | Path) -> dict:
    """Check that ``fem_dir`` is a FEM result folder and read its ``summary.json``.

    Raises
    ------
    ParameterError
        Naming the folder and what is wrong with it (missing, a file, another command's
        result, a missing or unreadable ``summary.json`` / ``case.toml`` / ``history.csv``).
    """
    folder = Path(fem_dir)
    if not folder.exists():
        raise _not_a_result(fem_dir, "no such folder")
    if not folder.is_dir():
        raise _not_a_result(fem_dir, "it is a file")
    owner = result_command(folder)
    if owner not in (None, "fem"):
        raise _not_a_result(fem_dir, f"it holds a result of 'thrombosim {owner}'")
    missing = [n for n in ("summary.json", "case.toml") if not (folder / n).is_file()]
    if missing:
        raise _not_a_result(fem_dir, "it has no " + " and no ".join(missing))
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise _not_a_result(fem_dir, f"summary.json cannot be read: {exc}") from None
    if not isinstance(summary, dict):
        raise _not_a_result(fem_dir, "summary.json is not a table of results")
    keys = _SUMMARY_KEYS + (_BONDED_KEYS if summary.get("stage") == "bonded" else ())
    absent = [k for k in keys if k not in summary]
    if absent:
        raise _not_a_result(fem_dir, "summary.json lacks " + ", ".join(absent))
    if summary["stage"] == "bonded" and not (folder / "history.csv").is_file():
        raise _not_a_result(fem_dir, "it has no history.csv")
    return summary


def _read_history(folder: Path) -> dict[str, np.ndarray]:
    try:
        with open(folder / "history.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        hist = {k: np.array([float(r[k]) if r[k] else np.nan for r in rows])
                for k in _HISTORY_COLUMNS}
    except (OSError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
        raise _not_a_result(folder, f"history.csv cannot be read: {exc}") from None
    if not rows:
        raise _not_a_result(folder, "history.csv has no rows")
    return hist


def compare_run(fem_dir: str | Path) -> dict:
    """Compare a FEM result folder with the chain model and the paper.

    Parameters
    ----------
    fem_dir : str or Path
        Folder written by :func:`~thrombosim.fem.pipeline.run_fem` (needs ``summary.json``,
        ``history.csv`` and ``case.toml``); it is only read.

    Returns
    -------
    dict
        ``rows`` (quantity, unit, chain, fem, relative difference fem vs chain, paper
        chain, paper FEM, note), ``history`` (per load level), ``notes``; ``fem_dir`` is
        the folder's name (never an absolute path).

    Raises
    ------
    ParameterError
        If ``fem_dir`` is not a readable FEM result folder.
    """
    import thrombosim

    folder = Path(fem_dir)
    summary = read_fem_dir(folder)
    setup = FemSetup.from_mapping(summary.get("setup", {}), path="summary.json setup")
    case = thrombosim.load_case(folder / "case.toml")
    if summary["stage"] != "bonded":
        return _compare_contact(folder, summary, case)
    hist = _read_history(folder)
    forces = hist["force_N"]
    chain = chain_at_fem_loads(case, setup, forces)
    paper = PAPER_REPORTED.get(round(case.clot.length, 6), {})
    el_fem, el_chain = hist["elongation_mm"][-1], chain["elongation"][-1] * 1e3
    vm_chain = chain["von_mises"][-1] / 1e3
    rows = [
        _row("elongation at peak load", "mm", el_chain, el_fem,
             paper.get("elongation_mm"), paper.get("elongation_mm"), "elongation"),
        _row("peak von Mises away from bonded edge", "kPa", vm_chain,
             summary["max_von_mises_free_kPa"], paper.get("chain_stress_kPa"),
             paper.get("fem_stress_kPa"), "stress_free"),
        _row("peak von Mises incl. bonded edge", "kPa", vm_chain,
             summary["max_von_mises_stress_kPa"], paper.get("chain_stress_kPa"),
             paper.get("fem_stress_kPa"), "stress_max"),
        _row("axial stress at mid free length", "kPa", vm_chain,
             summary["mid_free_axial_stress_kPa"], None, None, "stress_mid"),
    ]
    out = {
        "fem_dir": _folder_name(folder), "case": case.name, "stage": summary["stage"],
        "material": setup.material, "element_size_mm": summary["element_size_mm"],
        "nodes": summary["nodes"], "elements": summary["elements"],
        "ccx_time_s": summary["ccx_time_s"], "chain_slices": chain["slices"],
        "peak_force_N": float(forces[-1]), "rows": rows,
        "history": {"force_N": forces.tolist(), "fem_elongation_mm":
                    hist["elongation_mm"].tolist(), "chain_elongation_mm":
                    (chain["elongation"] * 1e3).tolist(), "fem_von_mises_free_kPa":
                    hist["max_von_mises_free_kPa"].tolist(), "chain_von_mises_kPa":
                    (chain["von_mises"] / 1e3).tolist()},
        "notes": {k: EXPLANATIONS[k] for k in ("paper",)},
    }
    return out


def _folder_name(folder: Path) -> str:
    """The name of a folder as stored in a comparison (never an absolute path)."""
    return Path(folder).resolve().name


EXPLANATIONS.update({
    "slide_force": (
        "Chain: Lame press-fit pressure x friction x contact area (thrombosim.model.contact, the "
        "chain model's resistive force). FEM: largest axial force on the pulled proximal face "
        "while the clot slides out of the fitted artery (Coulomb friction, penalty contact). "
        "They differ because (a) after the fit the FEM pressure is higher than Lame's "
        "(friction stops the nearly incompressible clot from extruding axially, so it is "
        "radially stiffer than Lame's plane-stress solid; the pressure also peaks at the "
        "ends of the fit), and (b) under the pull the clot stretches and contracts "
        "laterally (nu = 0.49), which relieves the fit: a radial interference of "
        "delta_r / r = 1.3 % is cancelled by an axial strain of about 2.7 %, so the "
        "pressure falls while the clot is loaded. The chain keeps Lame's constant "
        "pressure."),
    "pressure": (
        "Mean contact pressure: Lame's uniform value vs the FEM slide force / (mu pi d L_c)."),
    "paper_force": (
        "The paper's reference resistive force is 0.01 N (its Fig. 6, Lame with 0.04 mm)."),
})


def _compare_contact(folder: Path, summary: dict, case) -> dict:
    """Contact stage: FEM sliding force vs the chain's Lame resistive force."""
    from thrombosim.fem.case_model import lame_resistive_force

    lame = lame_resistive_force(case)
    rows = [
        _row("resistive (sliding) force", "N", lame["resistive_force_N"],
             summary.get("max_pull_force_N"), 0.01, None, "slide_force"),
        _row("mean contact pressure", "kPa", lame["pressure_Pa"] / 1e3,
             summary.get("mean_contact_pressure_from_slide_kPa"), None, None, "pressure"),
    ]
    out = {
        "fem_dir": _folder_name(folder), "case": case.name, "stage": summary["stage"],
        "material": summary.get("setup", {}).get("material", "case"),
        "element_size_mm": summary["element_size_mm"], "nodes": summary["nodes"],
        "elements": summary["elements"], "ccx_time_s": summary["ccx_time_s"],
        "chain_slices": case.clot.slices, "peak_force_N": summary.get("max_pull_force_N"),
        "rows": rows,
        "history": {"pull_displacement_mm": summary.get("pull_displacement_mm"),
                    "pull_force_N": summary.get("pull_force_N")},
        "notes": {"paper": EXPLANATIONS["paper_force"]},
    }
    return out


def write_comparison(out: dict, folder: str | Path) -> list[Path]:
    """Write ``comparison.json`` (strict JSON) and ``comparison.csv`` into ``folder``.

    ``folder`` must exist; commands pass the temporary folder of
    :func:`thrombosim.output.policy.atomic_output_dir`.
    """
    folder = Path(folder)
    files = [folder / "comparison.json", folder / "comparison.csv"]
    files[0].write_text(dumps(out) + "\n")
    with open(files[1], "w", newline="") as fh:
        w = csv.writer(fh)
        keys = ("quantity", "unit", "chain", "fem", "fem_vs_chain", "paper_chain",
                "paper_fem", "note")
        w.writerow(keys)
        for r in out["rows"]:
            w.writerow([r[k] for k in keys])
    return files


def _row(name, unit, chain, fem, paper_chain, paper_fem, key) -> dict:
    return {"quantity": name, "unit": unit, "chain": _r(chain), "fem": _r(fem),
            "fem_vs_chain": _r(_rel(fem, chain)), "paper_chain": paper_chain,
            "paper_fem": paper_fem, "note": EXPLANATIONS[key]}


def _r(x):
    return None if x is None else float(f"{float(x):.6g}")


def format_table(comparison: dict) -> str:
    """Plain-text table of :func:`compare_run`'s rows."""
    head = (f"{'quantity':40s} {'unit':4s} {'chain':>10s} {'FEM':>10s} {'FEM/chain-1':>11s} "
            f"{'paper ch.':>9s} {'paper FEM':>9s}")
    lines = [f"case {comparison['case']}, stage {comparison['stage']}, material "
             f"{comparison['material']}, {comparison['nodes']} nodes / {comparison['elements']}"
             f" C3D10, ccx {comparison['ccx_time_s'] or 0:.1f} s, chain N = "
             f"{comparison['chain_slices']}, peak force {comparison['peak_force_N'] or 0:.4g} N",
             head, "-" * len(head)]

    def f(x, w, p=4):
        return f"{'-':>{w}s}" if x is None else f"{x:>{w}.{p}g}"

    for j, r in enumerate(comparison["rows"]):
        rel = "-" if r["fem_vs_chain"] is None else f"{100 * r['fem_vs_chain']:+.1f} %"
        name = f"[{j + 1}] {r['quantity']}"
        lines.append(f"{name:40s} {r['unit']:4s} {f(r['chain'], 10)} "
                     f"{f(r['fem'], 10)} {rel:>11s} {f(r['paper_chain'], 9)} "
                     f"{f(r['paper_fem'], 9)}")
    lines += [f"  [{j + 1}] {r['note']}" for j, r in enumerate(comparison["rows"])]
    return "\n".join(lines)
