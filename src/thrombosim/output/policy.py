"""One output policy for every command: nothing the user owns is ever lost.

Rules (checked by :func:`check_output_dir` *before* any computation):

- results go to a folder of their own, written under a temporary name beside it and renamed
  into place when complete, so a failed run leaves nothing half-written;
- an existing folder is replaced only if it is a previous thrombosim result of the same
  command (it holds the marker file :data:`MARKER`), and only with ``overwrite=True``
  (``--overwrite``); a folder holding anything else is refused, whatever the flag;
- a file, the current folder or one of its parents, a folder that holds an input of the
  run (the case file, its suction table), or a location that cannot be written is refused;
- folders and files get the user's umask (not the 0700 of a temporary folder).

Single-file outputs (``circuit --csv FILE``) follow the same rules through
:func:`check_output_file` and :func:`atomic_output_file`: an existing file is replaced only
with ``overwrite=True``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from thrombosim.errors import OutputPathError

MARKER = ".thrombosim-result.json"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _writable_ancestor(path: Path) -> Path:
    """The nearest existing ancestor of ``path``; refuse a file or a read-only folder."""
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputPathError("--output", str(path), "a path whose parents are folders",
                              hint=f"{parent} is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError("--output", str(path), "a location you can write to",
                              hint=f"no write permission in {parent}")
    return parent


def _is_within(child: Path, parent: Path) -> bool:
    try:
        child.relative_to(parent)
    except ValueError:
        return False
    return True


def result_command(folder: Path) -> str | None:
    """The command that wrote the thrombosim result ``folder``, or ``None``."""
    marker = Path(folder) / MARKER
    if not marker.is_file():
        return None
    try:
        return str(json.loads(marker.read_text()).get("command"))
    except (OSError, ValueError, AttributeError):
        return None


def check_output_dir(path: str | Path, command: str, overwrite: bool = False,
                     inputs: Iterable[str | Path] = ()) -> Path:
    """Check that ``path`` may receive the results of ``command``; returns it resolved.

    Parameters
    ----------
    path : str or Path
        The results folder the user asked for.
    command : str
        The command writing it (``"run"``, ``"fem"``, ...), recorded in the marker.
    overwrite : bool
        Replace a previous result of the same command.
    inputs : iterable of path
        Files the run reads (case file, tables): no folder holding one is replaced.

    Returns
    -------
    Path
        The absolute target folder (not created).

    Raises
    ------
    OutputPathError
        With the reason and what to do instead (exit code 2).
    """
    target = Path(path).expanduser().absolute()
    resolved = Path(os.path.realpath(target))
    cwd = Path(os.path.realpath(Path.cwd()))
    if _is_within(cwd, resolved):
        raise OutputPathError("--output", str(path), "a new folder for the results",
                              hint="it is the current folder or one of its parents")
    for item in inputs:
        f = Path(os.path.realpath(Path(item).expanduser().absolute()))
        if _is_within(f, resolved):
            raise OutputPathError("--output", str(path), "a folder that holds no input",
                                  hint=f"it contains {f.name}, an input of this run")
    if target.exists() or target.is_symlink():
        if not target.is_dir():
            raise OutputPathError("--output", str(path), "a folder (new, or a previous "
                                  "result)", hint="it is a file")
        entries = list(target.iterdir())
        if entries:
            owner = result_command(target)
            if owner is None:
                raise OutputPathError("--output", str(path), "a new or empty folder, or a "
                                      "previous thrombosim result", hint="it holds files "
                                      "that thrombosim did not write; choose another folder")
            if owner != command:
                raise OutputPathError("--output", str(path), f"a result of '{command}'",
                                      hint=f"it holds a result of 'thrombosim {owner}'")
            if not overwrite:
                raise OutputPathError("--output", str(path), "a new folder, or --overwrite "
                                      "to replace this previous result",
                                      hint=f"it holds a result of 'thrombosim {command}'")
        if not os.access(target, os.W_OK | os.X_OK) or not os.access(target.parent, os.W_OK):
            raise OutputPathError("--output", str(path), "a location you can write to",
                                  hint="no write permission")
    else:
        _writable_ancestor(target)
    return target


def _apply_umask(root: Path) -> None:
    mask = _umask()
    os.chmod(root, 0o777 & ~mask)
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            os.chmod(os.path.join(dirpath, d), 0o777 & ~mask)
        for f in filenames:
            os.chmod(os.path.join(dirpath, f), 0o666 & ~mask)


@contextmanager
def atomic_output_dir(path: str | Path, command: str, overwrite: bool = False,
                      inputs: Iterable[str | Path] = ()) -> Iterator[Path]:
    """Yield a temporary folder that becomes ``path`` only if the block succeeds.

    The policy of :func:`check_output_dir` is checked again on entry (the caller should
    also check it before computing). On success the marker is written, the user's umask is
    applied and a previous result of the same command is replaced; on any error the
    temporary folder is removed and ``path`` is untouched.

    Parameters
    ----------
    path : str or Path
        The results folder the user asked for.
    command : str
        The command writing it (``"run"``, ``"fem"``, ...), recorded in the marker.
    overwrite : bool
        Replace a previous result of the same command.
    inputs : iterable of path
        Files the run reads (case file, tables): no folder holding one is replaced.

    Returns
    -------
    Path
        (yields) The temporary folder to write into, beside ``path``.
    """
    target = check_output_dir(path, command, overwrite, inputs)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        yield tmp
        from thrombosim import __version__

        (tmp / MARKER).write_text(json.dumps({"command": command, "version": __version__})
                                  + "\n")
        _apply_umask(tmp)
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old",
                                        dir=target.parent))
            os.replace(target, old / "previous")
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def check_output_file(path: str | Path, overwrite: bool = False,
                      inputs: Iterable[str | Path] = ()) -> Path:
    """Check that the single file ``path`` may be written; returns it absolute.

    An existing file is replaced only with ``overwrite``; a folder, an input of the run or
    an unwritable location is refused (:class:`~thrombosim.errors.OutputPathError`).

    Parameters
    ----------
    path : str or Path
        The file the user asked for.
    overwrite : bool
        Replace an existing file.
    inputs : iterable of path
        Files the run reads: none of them is overwritten.

    Returns
    -------
    Path
        The absolute target file (not created).
    """
    target = Path(path).expanduser().absolute()
    real = os.path.realpath(target)
    for item in inputs:
        if os.path.realpath(Path(item).expanduser().absolute()) == real:
            raise OutputPathError("--output", str(path), "a file other than the inputs",
                                  hint="it is an input of this run")
    if target.is_dir():
        raise OutputPathError("--output", str(path), "a file name", hint="it is a folder")
    if target.exists():
        if not overwrite:
            raise OutputPathError("--output", str(path), "a new file, or --overwrite to "
                                  "replace it", hint="the file exists")
        if not os.access(target.parent, os.W_OK):
            raise OutputPathError("--output", str(path), "a location you can write to",
                                  hint="no write permission")
    else:
        _writable_ancestor(target)
    return target


@contextmanager
def atomic_output_file(path: str | Path, overwrite: bool = False,
                       inputs: Iterable[str | Path] = ()) -> Iterator[Path]:
    """Yield a temporary file name that is renamed to ``path`` if the block succeeds.

    Parameters
    ----------
    path : str or Path
        The file the user asked for.
    overwrite : bool
        Replace an existing file.
    inputs : iterable of path
        Files the run reads: none of them is overwritten.

    Returns
    -------
    Path
        (yields) The temporary file to write, beside ``path``.
    """
    target = check_output_file(path, overwrite, inputs)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
