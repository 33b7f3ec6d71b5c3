"""Run CalculiX (``ccx``) on a deck: executable check, threads, timeout, error tail.

CalculiX buffers its .dat output, so a killed run loses it: runs are bounded by the
increment limit in the deck first, and by a wall-clock timeout only as a guard. A failed,
diverged or timed-out run raises :class:`~thrombosim.errors.ExternalToolError` carrying the
last lines of CalculiX's output (through :func:`thrombosim.engines.run_logged`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

from thrombosim.engines import environment, log_tail, require_executable, run_logged
from thrombosim.errors import ExternalToolError

log = logging.getLogger(__name__)

CCX_INSTALL_HINT = ("CalculiX is needed for the FEM stages: install the Debian package "
                    "'calculix-ccx' (apt-get install calculix-ccx), or put a 'ccx' "
                    "executable on PATH")

#: Phrases in CalculiX's output that mean the step did not finish.
FAILURE_MARKERS = (
    "*ERROR", "nonpositive jacobian", "increment size smaller than minimum",
    "too many cutbacks", "maximum number of increments reached", "Job aborted",
)


@dataclass(frozen=True)
class RunInfo:
    """Outcome of a CalculiX run.

    Attributes
    ----------
    wall_time : float
        Elapsed time [s].
    threads : int
        Threads given to CalculiX.
    increments : int
        Converged increments counted in the output.
    log_file : Path
        File with CalculiX's stdout and stderr.
    """

    wall_time: float
    threads: int
    increments: int
    log_file: Path


def find_ccx(executable: str = "ccx") -> str:
    """Full path of the CalculiX executable, or raise naming the package to install."""
    return require_executable(executable, CCX_INSTALL_HINT)


def run_ccx(deck: str | Path, threads: int = 2, timeout: float = 600.0,
            executable: str = "ccx") -> RunInfo:
    """Run CalculiX on ``deck`` in its directory.

    Parameters
    ----------
    deck : str or Path
        The ``.inp`` file; outputs (``.dat``, ``.frd``, ``.sta``) are written beside it.
    threads : int
        OpenMP threads (``OMP_NUM_THREADS``, ``CCX_NPROC_EQUATION_SOLVER``).
    timeout : float
        Wall-clock limit [s].
    executable : str
        Name or path of the ccx executable.

    Returns
    -------
    RunInfo

    Raises
    ------
    ExternalToolError
        If ccx is missing, times out, exits non-zero or reports a failed step; the message
        carries the tail of its output.
    """
    exe = find_ccx(executable)
    deck = Path(deck)
    env = environment(OMP_NUM_THREADS=str(threads), CCX_NPROC_EQUATION_SOLVER=str(threads),
                      CCX_NPROC_RESULTS=str(threads))
    log_file = deck.with_suffix(".log")
    t0 = time.perf_counter()
    log.info("running %s %s with %d threads (timeout %.0f s)", exe, deck.stem, threads, timeout)
    try:
        run_logged([exe, "-i", deck.stem], log_file, timeout, "ccx", cwd=deck.parent, env=env,
                   fatal_markers=FAILURE_MARKERS)
    except ExternalToolError as exc:
        if time.perf_counter() - t0 >= timeout:
            raise ExternalToolError(
                "ccx", f"no result within the timeout of {timeout:g} s (raise --timeout, "
                "coarsen the mesh or lower the increment limit)", exc.output_tail) from None
        raise
    wall = time.perf_counter() - t0
    if "Job finished" not in log_file.read_text(errors="replace"):
        raise ExternalToolError("ccx", f"the run of {deck.name} did not finish",
                                log_tail(log_file))
    increments = _count_increments(deck.with_suffix(".sta"))
    log.info("ccx finished in %.1f s (%d increments)", wall, increments)
    return RunInfo(wall_time=wall, threads=threads, increments=increments, log_file=log_file)


def _count_increments(sta: Path) -> int:
    """Converged increments listed in CalculiX's .sta file."""
    if not sta.exists():
        return 0
    n = 0
    for line in sta.read_text(errors="replace").splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0].isdigit() and parts[1].isdigit():
            n += 1
    return n
