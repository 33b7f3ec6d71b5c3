"""Figures of the FEM check: chain vs FEM against load, and stress along the clot axis.

matplotlib is imported inside the functions; each takes ``ax=None`` and returns the axes.
"""

from __future__ import annotations

import csv
from pathlib import Path


def plot_elongation_vs_load(comparison: dict, ax=None):
    """Clot elongation [mm] against the suction force [N], chain vs FEM."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(5, 4))[1]
    h = comparison["history"]
    ax.plot(h["force_N"], h["fem_elongation_mm"], "o-", label="FEM (CalculiX)")
    ax.plot(h["force_N"], h["chain_elongation_mm"], "s--",
            label=f"chain, N = {comparison['chain_slices']}")
    ax.set_xlabel("suction force [N]")
    ax.set_ylabel("elongation [mm]")
    ax.legend()
    ax.grid(alpha=0.3)
    return ax


def plot_stress_vs_load(comparison: dict, ax=None):
    """Peak von Mises stress [kPa] (FEM away from the bonded edge) against force [N]."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(5, 4))[1]
    h = comparison["history"]
    ax.plot(h["force_N"], h["fem_von_mises_free_kPa"], "o-",
            label="FEM, away from bonded edge")
    ax.plot(h["force_N"], h["chain_von_mises_kPa"], "s--", label="chain")
    ax.set_xlabel("suction force [N]")
    ax.set_ylabel("peak von Mises stress [kPa]")
    ax.legend()
    ax.grid(alpha=0.3)
    return ax


def plot_axis_stress(fem_dir: str | Path, ax=None):
    """Von Mises and axial stress along the axis at the last output time."""
    import matplotlib.pyplot as plt

    ax = ax or plt.subplots(figsize=(6, 4))[1]
    with open(Path(fem_dir) / "axis_stress.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    x = [float(r["x_from_distal_mm"]) for r in rows]
    ax.plot(x, [float(r["von_mises_kPa"]) for r in rows], "o-", label="von Mises")
    ax.plot(x, [float(r["axial_stress_kPa"]) for r in rows], "s--", label="axial")
    ax.set_xlabel("distance from the distal face [mm]")
    ax.set_ylabel("stress near the axis [kPa]")
    ax.legend()
    ax.grid(alpha=0.3)
    return ax


def save_comparison_figures(comparison: dict, folder: str | Path,
                            fem_dir: str | Path | None = None) -> list[Path]:
    """Write ``comparison.png`` (elongation and stress vs load) and ``axis_stress.png``.

    Parameters
    ----------
    comparison : dict
        A bonded-stage comparison (:func:`~thrombosim.fem.compare.compare_run`).
    folder : str or Path
        Existing folder the PNG files are written into.
    fem_dir : str or Path, optional
        The FEM result folder (its ``axis_stress.csv``); default ``folder``.

    Returns
    -------
    list of Path
        The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    plot_elongation_vs_load(comparison, a)
    plot_stress_vs_load(comparison, b)
    fig.suptitle(f"{comparison['case']}: chain vs FEM ({comparison['stage']})")
    fig.tight_layout()
    out = [folder / "comparison.png", folder / "axis_stress.png"]
    fig.savefig(out[0], dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    plot_axis_stress(folder if fem_dir is None else fem_dir, ax)
    fig.tight_layout()
    fig.savefig(out[1], dpi=120)
    plt.close(fig)
    return out
