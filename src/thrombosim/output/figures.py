"""Figures like the paper's: displacement (Fig. 11), stress (Fig. 12), stress-elongation (14).

matplotlib is imported inside the functions; each takes ``ax=None`` and returns the axes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from thrombosim.case.units import to_unit
from thrombosim.simulation import SimulationResult


def _axes(ax):
    if ax is None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    return ax


def _slice_lines(ax, t, values):
    """One line per slice; beyond 10 slices coloured along a colour map with a colour bar."""
    n = values.shape[1]
    if n <= 10:
        for j in range(n):
            ax.plot(t, values[:, j], lw=1.2, label=f"slice {j + 1}")
        return
    import matplotlib as mpl

    cmap = mpl.colormaps["viridis"]
    for j in range(n):
        ax.plot(t, values[:, j], lw=1.0, color=cmap(j / (n - 1)))
    sm = mpl.cm.ScalarMappable(cmap=cmap, norm=mpl.colors.Normalize(1, n))
    ax.figure.colorbar(sm, ax=ax, label="slice (1 = proximal)")


def plot_displacement(result: SimulationResult, ax=None):
    """Displacement of each slice vs time [mm] (the paper's Fig. 11)."""
    ax = _axes(ax)
    t = result.output.time
    d = to_unit(result.fields["displacement"], "mm")
    _slice_lines(ax, t, d)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("displacement [mm]")
    ax.set_title(f"{result.case.name}: displacement of each slice")
    _finish(ax, d.shape[1])
    return ax


def plot_stress(result: SimulationResult, ax=None, variable: str = "von_mises_stress"):
    """Stress of each slice vs time [kPa] (the paper's Fig. 12).

    Parameters
    ----------
    result : SimulationResult
        A run.
    ax : matplotlib Axes, optional
        Where to draw (a new figure if omitted).
    variable : str
        A per-slice stress of the result (``von_mises_stress``, ``axial_stress``, ...).

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    t = result.output.time
    s = to_unit(result.fields[variable], "kPa")
    _slice_lines(ax, t, s)
    limit = to_unit(result.case.failure.stress_limit, "kPa")
    if limit <= 2.0 * max(float(s.max()), 1e-12):
        ax.axhline(limit, color="r", ls="--", lw=1, label="stress limit")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{variable.replace('_', ' ')} [kPa]")
    ax.set_title(f"{result.case.name}: stress of each slice")
    _finish(ax, s.shape[1])
    return ax


def plot_stress_elongation(result: SimulationResult, ax=None, label: str | None = None):
    """Maximum von Mises stress over the slices vs clot elongation (the paper's Fig. 14).

    Parameters
    ----------
    result : SimulationResult
        A run.
    ax : matplotlib Axes, optional
        Where to draw (a new figure if omitted).
    label : str, optional
        Legend label (default: the case name).

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    e = to_unit(result.fields["clot_elongation"], "mm")
    s = to_unit(result.fields["von_mises_stress"].max(axis=1), "kPa")
    ax.plot(e, s, lw=1.5, label=label or result.case.name)
    i = int(np.argmax(s))
    ax.plot(e[i], s[i], "o", ms=4)
    ax.annotate(f"{s[i]:.3g} kPa at {e[i]:.3g} mm", (e[i], s[i]), textcoords="offset points",
                xytext=(-10, -12), ha="right", fontsize=8)
    ax.set_xlabel("clot elongation [mm]")
    ax.set_ylabel("max von Mises stress [kPa]")
    ax.set_title("stress vs elongation")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def _finish(ax, n_lines: int) -> None:
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, ncol=2 if n_lines > 6 else 1)


def save_standard_figures(result: SimulationResult, folder: str | Path) -> list[Path]:
    """Write ``displacement.png``, ``stress.png``, ``stress_elongation.png`` into ``folder``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    folder = Path(folder)
    paths = []
    for name, fn in (("displacement", plot_displacement), ("stress", plot_stress),
                     ("stress_elongation", plot_stress_elongation)):
        fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
        fn(result, ax=ax)
        fig.tight_layout()
        path = folder / f"{name}.png"
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths
