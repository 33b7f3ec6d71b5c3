"""Adapters for external engines: optional Python packages and executables.

Every engine (gmsh, meshio, CalculiX, OpenFOAM, foamlib, BondGraphTools) is reached through
these few functions, so that a missing piece is found *before* a long run starts and is
reported with what to install, and every program runs with a timeout and keeps its log.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from thrombosim.errors import ExternalToolError

#: the Debian packages the gmsh wheel needs on a bare machine
GMSH_SYSTEM_LIBRARIES = "libglu1-mesa libgl1 libxrender1 libxcursor1 libxft2 libxinerama1"

TAIL_LINES = 30


def import_optional(module: str, extra: str, hint: str = "") -> ModuleType:
    """Import an optional dependency or raise :class:`ExternalToolError` naming the extra.

    Parameters
    ----------
    module : str
        Module name (``"gmsh"``, ``"meshio"``, ``"foamlib"``).
    extra : str
        The thrombosim extra that installs it (``"fem"``, ``"cfd"``).
    hint : str, optional
        Anything else needed (system libraries).

    Returns
    -------
    module
        The imported module.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        msg = (f"the Python package {module} is not installed: "
               f"pip install 'thrombosim[{extra}]'")
        if hint:
            msg += f" ({hint})"
        raise ExternalToolError(module, f"{msg}: {exc}") from None
    except OSError as exc:  # a wheel whose shared libraries are missing
        raise ExternalToolError(module, f"the Python package {module} is installed but "
                                f"cannot load its libraries ({hint or exc}): {exc}") from None


def import_gmsh(extra: str) -> ModuleType:
    """The gmsh module, or an error naming the extra and the system libraries."""
    return import_optional("gmsh", extra, hint="on a bare Debian machine the wheel also "
                           f"needs: apt-get install {GMSH_SYSTEM_LIBRARIES}")


@contextmanager
def gmsh_session(extra: str, model: str, options: dict[str, float] | None = None
                 ) -> Iterator[ModuleType]:
    """gmsh initialised without its terminal output, with one model ``model`` and the
    numeric ``options`` set, finalised whatever happens in the block.

    Parameters
    ----------
    extra : str
        The package extra that brings gmsh (named if it is missing).
    model : str
        Name of the model added.
    options : dict, optional
        gmsh numeric options, e.g. ``{"General.NumThreads": 2}``.

    Yields
    ------
    module
        The gmsh module, ready to build the model.
    """
    gmsh = import_gmsh(extra)
    gmsh.initialize(interruptible=False)  # keep the caller's signal handlers
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        for name, value in (options or {}).items():
            gmsh.option.setNumber(name, value)
        gmsh.model.add(model)
        yield gmsh
    finally:
        gmsh.finalize()


def require_executable(name: str, install_hint: str) -> str:
    """Full path of the program ``name`` on PATH, or raise naming what to install."""
    path = shutil.which(name)
    if path is None:
        raise ExternalToolError(name, f"'{name}' not found on PATH. {install_hint}")
    return path


def log_tail(source: str | Path, lines: int = TAIL_LINES) -> str:
    """The last ``lines`` lines of a log file (a :class:`~pathlib.Path`) or of a text."""
    if isinstance(source, Path):
        try:
            with open(source, errors="replace") as fh:
                return "".join(deque(fh, maxlen=lines)).rstrip("\n")
        except OSError:
            return ""
    return "\n".join(str(source).rstrip().splitlines()[-lines:])


@dataclass(frozen=True)
class RunLog:
    """How an external program ran: exit code, log file and the tail of its output."""

    returncode: int
    log_file: Path
    tail: str


def run_logged(args: list[str], log_file: str | Path, timeout: float, tool: str,
               cwd: str | Path | None = None, env: dict[str, str] | None = None,
               fatal_markers: tuple[str, ...] = ()) -> RunLog:
    """Run a program with its output in ``log_file``, within ``timeout`` seconds.

    Parameters
    ----------
    args : list of str
        Command and arguments.
    log_file : path
        Where stdout and stderr go.
    timeout : float
        Wall-clock limit [s].
    tool : str
        Name used in errors.
    cwd, env : optional
        Working folder and environment of the process.
    fatal_markers : tuple of str
        Texts in the log that mean failure even with exit code 0 (case-insensitive).

    Returns
    -------
    RunLog
        Exit code (0), the log file and the tail of its output.

    Raises
    ------
    ExternalToolError
        On a timeout, a non-zero exit or a fatal marker, with the tail of the log.
    """
    log_file = Path(log_file)
    with open(log_file, "w") as fh:
        try:
            proc = subprocess.run(args, cwd=cwd, env=env, stdout=fh, stderr=subprocess.STDOUT,
                                  timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise ExternalToolError(tool, f"no result within the timeout of {timeout:g} s",
                                    log_tail(log_file)) from None
        except OSError as exc:
            raise ExternalToolError(tool, f"could not be started: {exc}") from None
    tail = log_tail(log_file)
    text = log_file.read_text(errors="replace").lower() if fatal_markers else ""
    found = [m for m in fatal_markers if m.lower() in text]
    if proc.returncode != 0 or found:
        what = f"exit code {proc.returncode}" + (f", reported {found}" if found else "")
        raise ExternalToolError(tool, f"failed ({what})", tail)
    return RunLog(proc.returncode, log_file, tail)


def environment(**extra: str) -> dict[str, str]:
    """The current environment with ``extra`` variables set (for engine processes)."""
    return dict(os.environ, **extra)
