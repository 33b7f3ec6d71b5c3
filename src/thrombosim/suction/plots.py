"""Plots of the circuit response (matplotlib imported only here, inside the functions)."""

from __future__ import annotations

from typing import Any

from thrombosim.suction.simulate import CircuitResult


def plot_circuit(result: CircuitResult, axes: Any = None) -> Any:
    """Face suction [kPa], flow [mL/s] and aspirated volume [mL] against time [s].

    Parameters
    ----------
    result : CircuitResult
    axes : sequence of three matplotlib Axes, or None to make a new figure.

    Returns
    -------
    The three axes.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(3, 1, sharex=True, figsize=(6, 7), constrained_layout=True)
    t = result.time
    axes[0].plot(t, result.face_suction / 1e3, label="face")
    axes[0].plot(t, result.source_suction / 1e3, "--", label="source input")
    axes[0].set_ylabel("suction [kPa]")
    axes[0].legend(loc="best")
    axes[1].plot(t, result.flow * 1e6)
    axes[1].set_ylabel("flow into tip [mL/s]")
    axes[2].plot(t, result.aspirated_volume * 1e6)
    axes[2].set_ylabel("aspirated [mL]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        if result.contact_time > t[0] and result.contact_time <= t[-1]:
            ax.axvline(result.contact_time, color="0.6", lw=0.8)
    return axes
