"""Running the OpenFOAM tools of a tip case: environment, timeouts, torque-based stopping.

The Debian package ``openfoam`` (v1912) puts its binaries on PATH but they need
``WM_PROJECT_DIR`` pointing at the package's ``share/openfoam`` folder (for
``etc/controlDict`` and the function-object libraries); :func:`foam_environment` sets it
when it is missing. Runs are serial (Debian's scotch decomposition is a stub, and on two
cores serial was faster).

simpleFoam is stopped on the quantities we want, not only on residuals (the pressure
residual can stall near 6e-5 while the torque has long settled): :func:`run_simple` reads
the per-iteration wall moment and force written by the ``forces`` function objects and the
inlet pressure, and when the averages of all three over the last two ``window``
iteration blocks agree within ``torque_tolerance`` (relative; see :func:`torque_converged`),
it sets ``stopAt writeNow`` in ``controlDict``; OpenFOAM
re-reads the modified dictionary, writes the fields and exits normally.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from thrombosim.cfd.options import CfdSetup
from thrombosim.engines import log_tail, require_executable, run_logged
from thrombosim.errors import ExternalToolError

log = logging.getLogger(__name__)

TOOLS = ("gmshToFoam", "simpleFoam", "postProcess")
_INSTALL = ("Install the Debian package 'openfoam' (apt-get install openfoam; v1912 is "
            "the tested version).")
_TAIL_LINES = 40
_FATAL = ("FOAM FATAL",)


@dataclass(frozen=True)
class SolverRun:
    """How a simpleFoam run went.

    Attributes
    ----------
    iterations : int
        SIMPLE iterations done.
    converged : bool
        Whether the torque/force/pressure criterion (or OpenFOAM's residual control)
        was met before ``max_iterations``.
    reason : str
        ``"torque"``, ``"residuals"`` or ``"max-iterations"``.
    runtime : float
        Wall-clock time of the solver [s].
    residuals : dict of float
        OpenFOAM's normalised initial residual of each field in the last iteration [-].
    """

    iterations: int
    converged: bool
    reason: str
    runtime: float
    residuals: dict[str, float] = field(default_factory=dict)

    def state(self) -> str:
        """One line on how the run ended (for messages on stderr)."""
        res = ", ".join(f"{k} {v:.2g}" for k, v in self.residuals.items())
        how = {"torque": "torque, force and pressure settled",
               "residuals": "residual control met",
               "max-iterations": "stopped at the iteration limit, monitors still changing"}
        text = (f"{'converged' if self.converged else 'NOT converged'} after "
                f"{self.iterations} SIMPLE iterations ({how.get(self.reason, self.reason)})")
        return text + (f"; final initial residuals: {res}" if res else "")


def foam_root() -> Path | None:
    """The OpenFOAM project folder (with ``etc/controlDict``) or ``None``."""
    env = os.environ.get("WM_PROJECT_DIR")
    candidates = [Path(env)] if env else []
    exe = shutil.which("simpleFoam")
    if exe:
        prefix = Path(os.path.realpath(exe)).parent.parent
        candidates += [prefix / "share" / "openfoam", prefix / "lib" / "openfoam"]
    candidates.append(Path("/usr/share/openfoam"))
    for c in candidates:
        if (c / "etc" / "controlDict").is_file():
            return c
    return None


def foam_environment() -> dict[str, str]:
    """Process environment for OpenFOAM tools, with ``WM_PROJECT_DIR`` set."""
    env = dict(os.environ)
    root = foam_root()
    if root is not None:
        env["WM_PROJECT_DIR"] = str(root)
    env.setdefault("FOAM_SIGFPE", "true")
    return env


def check_openfoam(tools: tuple[str, ...] = TOOLS) -> None:
    """Raise :class:`ExternalToolError` if an OpenFOAM executable or its data is missing."""
    for tool in tools:
        require_executable(tool, _INSTALL)
    if foam_root() is None:
        raise ExternalToolError("OpenFOAM", "found the executables but not the project folder "
                                "with etc/controlDict; set WM_PROJECT_DIR (the Debian package "
                                "puts it in /usr/share/openfoam)")


def run_tool(args: list[str], case_dir: Path, log_name: str, timeout: float) -> Path:
    """Run one OpenFOAM utility on ``case_dir`` with its output in ``log.<name>``.

    Parameters
    ----------
    args : list of str
        The utility and its arguments (``-case`` is added).
    case_dir : Path
        The case folder.
    log_name : str
        The log is ``case_dir / f"log.{log_name}"``.
    timeout : float
        Wall-clock limit [s].

    Returns
    -------
    Path
        The log file.

    Raises
    ------
    ExternalToolError
        On a non-zero exit, a ``FOAM FATAL`` message or a timeout, with the log tail.
    """
    log_path = case_dir / f"log.{log_name}"
    run_logged([*args, "-case", str(case_dir)], log_path, timeout, args[0],
               env=foam_environment(), fatal_markers=_FATAL)
    return log_path


def gmsh_to_foam(msh: Path, case_dir: Path, timeout: float = 300.0) -> None:
    """Convert an MSH 2.2 mesh into ``case_dir/constant/polyMesh``.

    gmshToFoam crashes on a wrong path instead of saying so, hence the check.

    Parameters
    ----------
    msh : Path
        Mesh file in MSH 2.2 format.
    case_dir : Path
        OpenFOAM case folder.
    timeout : float
        Wall-clock limit of gmshToFoam [s].
    """
    msh = Path(msh).resolve()
    if not msh.is_file():
        raise ExternalToolError("gmshToFoam", f"mesh file {msh} does not exist")
    if "$MeshFormat\n2.2" not in msh.read_text()[:64]:
        raise ExternalToolError("gmshToFoam", f"{msh} is not an MSH 2.2 file")
    run_tool(["gmshToFoam", str(msh)], case_dir, "gmshToFoam", timeout)


def read_dat(path: Path) -> np.ndarray:
    """Numbers of an OpenFOAM function-object ``.dat`` file, one row per iteration.

    Parentheses are dropped; comment lines and a partly written last line are skipped.
    """
    try:
        text = path.read_text()
    except OSError:
        return np.empty((0, 0))
    rows = []
    for line in text.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            rows.append([float(t) for t in line.replace("(", " ").replace(")", " ").split()])
        except ValueError:
            continue
    if not rows:
        return np.empty((0, 0))
    n = len(rows[0])
    return np.array([r for r in rows if len(r) == n])


def monitor_history(case_dir: Path) -> dict[str, np.ndarray]:
    """Per-iteration monitors: ``iteration``, ``moment_z``, ``force_z`` (walls), ``p_inlet``.

    Moments and forces are summed over the wall patches [N m, N]; ``p_inlet`` is the
    kinematic area-average pressure at the inlet [m^2/s^2].
    """
    pp = case_dir / "postProcessing"
    moment = force = None
    it = None
    for d in sorted(pp.glob("forces_*")):
        m = read_dat(d / "0" / "moment.dat")
        f = read_dat(d / "0" / "force.dat")
        if m.size == 0 or f.size == 0:
            return {}
        n = min(len(m), len(f)) if moment is None else min(len(m), len(f), len(moment))
        moment = m[:n, 3] if moment is None else moment[:n] + m[:n, 3]
        force = f[:n, 3] if force is None else force[:n] + f[:n, 3]
        it = m[:n, 0]
    p = read_dat(pp / "p_inlet" / "0" / "surfaceFieldValue.dat")
    if it is None or p.size == 0:
        return {}
    n = min(len(it), len(p))
    return {"iteration": it[:n], "moment_z": moment[:n], "force_z": force[:n],
            "p_inlet": p[:n, 1]}


def torque_converged(history: dict[str, np.ndarray], window: int, tolerance: float,
                     moment_floor: float, oscillation: float = 0.02) -> bool:
    """Whether wall moment, axial force and inlet pressure have settled.

    For each monitor, the means over the last two windows of ``window`` iterations must
    agree within ``tolerance`` times its magnitude, and its spread (max - min) over the
    last window must stay below ``oscillation`` times the magnitude. Fine meshes of the
    ribbed tip keep a bounded oscillation of a few 0.1 % that never dies out, so a
    criterion on the spread alone would run to ``max_iterations``. The moment's magnitude
    is taken at least ``moment_floor`` [N m] so that a straight tube (moment ~ 0) can
    converge.

    Parameters
    ----------
    history : dict of ndarray
        Monitor histories: ``iteration``, ``moment_z`` [N m], ``force_z`` [N] and
        ``p_inlet`` [m^2/s^2] (kinematic).
    window : int
        Iterations per averaging window.
    tolerance : float
        Largest relative change of a monitor's mean between the last two windows [-].
    moment_floor : float
        Smallest magnitude used for the moment [N m].
    oscillation : float
        Largest relative spread of a monitor over the last window [-].

    Returns
    -------
    bool
        True once every monitor has settled.
    """
    if not history or len(history["iteration"]) < 2 * window:
        return False
    for key, floor in (("moment_z", moment_floor), ("force_z", 0.0), ("p_inlet", 0.0)):
        last = history[key][-window:]
        before = history[key][-2 * window:-window]
        scale = max(abs(last.mean()), floor)
        if scale == 0:
            return False
        if abs(last.mean() - before.mean()) > tolerance * scale:
            return False
        if np.ptp(last) > oscillation * scale:
            return False
    return True


def _request_stop(case_dir: Path) -> None:
    from thrombosim.engines import import_optional

    foamlib = import_optional("foamlib", "cfd")
    foamlib.FoamFile(case_dir / "system" / "controlDict")["stopAt"] = "writeNow"


def run_simple(case_dir: Path, setup: CfdSetup, moment_scale: float,
               poll: float = 0.5) -> SolverRun:
    """Run simpleFoam serially until the torque criterion, residual control or the end.

    Parameters
    ----------
    case_dir : Path
        Complete case (mesh, ``0``, ``system``, ``constant``).
    setup : CfdSetup
        ``max_iterations``, ``torque_tolerance``, ``window`` and ``timeout``.
    moment_scale : float
        Reference moment rho Q U R [N m]; 1 % of it is the floor of the moment criterion.
    poll : float
        Seconds between looks at the monitors.

    Returns
    -------
    SolverRun
        Iterations, convergence and its reason, run time [s] and the final residuals.

    Raises
    ------
    ExternalToolError
        If simpleFoam is missing, fails or exceeds ``setup.timeout`` (with the log tail).
    """
    check_openfoam(("simpleFoam",))
    log_path = case_dir / "log.simpleFoam"
    t0 = time.monotonic()
    stop_requested = False
    with open(log_path, "w") as out:
        proc = subprocess.Popen(["simpleFoam", "-case", str(case_dir)], stdout=out,
                                stderr=subprocess.STDOUT, env=foam_environment())
        try:
            while proc.poll() is None:
                if time.monotonic() - t0 > setup.timeout:
                    proc.terminate()
                    try:
                        proc.wait(timeout=10)
                    except subprocess.TimeoutExpired:
                        proc.kill()
                        proc.wait()
                    raise ExternalToolError("simpleFoam",
                                            f"timed out after {setup.timeout:g} s",
                                            log_tail(log_path, _TAIL_LINES))
                if not stop_requested and torque_converged(
                        monitor_history(case_dir), setup.window, setup.torque_tolerance,
                        0.01 * moment_scale):
                    _request_stop(case_dir)
                    stop_requested = True
                    log.info("torque criterion met, stopping simpleFoam")
                time.sleep(poll)
        finally:
            if proc.poll() is None:  # an exception above: do not leave the solver behind
                proc.kill()
                proc.wait()
    runtime = time.monotonic() - t0
    tail = log_tail(log_path, _TAIL_LINES)
    if proc.returncode != 0 or "FOAM FATAL" in tail:
        raise ExternalToolError("simpleFoam", f"failed with exit code {proc.returncode}", tail)
    history = monitor_history(case_dir)
    iterations = int(history["iteration"][-1]) if history else 0
    if stop_requested:
        reason = "torque"
    elif "SIMPLE solution converged" in tail:
        reason = "residuals"
    else:
        reason = "max-iterations"
    converged = reason != "max-iterations"
    if not converged:
        log.warning("simpleFoam reached %d iterations without meeting the torque criterion",
                    iterations)
    return SolverRun(iterations=iterations, converged=converged, reason=reason,
                     runtime=runtime, residuals=final_residuals(log_path))


_RESIDUAL = re.compile(r"Solving for (\w+), Initial residual = ([-+0-9.eE]+)")


def final_residuals(log_path: Path) -> dict[str, float]:
    """Initial residuals of the last SIMPLE iteration in a simpleFoam log [-].

    OpenFOAM's normalised residuals of the linear systems at the start of the iteration,
    one per solved field (``Ux``, ``Uy``, ``Uz``, ``p``); for ``p``, solved once per
    non-orthogonal corrector, the first solve of the iteration. Empty if the log holds no
    complete iteration.
    """
    try:
        text = Path(log_path).read_text(errors="replace")
    except OSError:
        return {}
    blocks = re.split(r"^Time = ", text, flags=re.MULTILINE)[1:]
    for block in reversed(blocks):
        out: dict[str, float] = {}
        for name, value in _RESIDUAL.findall(block):
            if name not in out:
                try:
                    out[name] = float(value)
                except ValueError:
                    continue
        if "p" in out:
            return out
    return {}
