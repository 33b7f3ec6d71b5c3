"""Sweeps: many variants of one case, every one through the one ``simulate`` entry point.

:mod:`thrombosim.sweep.figure13` holds labelled override sets (:func:`run_sweep`) and the
paper's Figure 13 (:func:`figure13`).
"""

from thrombosim.sweep.figure13 import (
    FIGURE13_COLUMNS,
    HELIX_ORDER,
    figure13,
    plot_figure13,
    run_sweep,
    write_figure13,
)

__all__ = ["FIGURE13_COLUMNS", "HELIX_ORDER", "figure13", "plot_figure13", "run_sweep",
           "write_figure13"]
