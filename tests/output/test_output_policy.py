"""The output policy: nothing the user owns is lost, a bad location is refused up front."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from thrombosim.cli import main
from thrombosim.output.policy import MARKER

FAST = ["--set", "solver.duration=0.2 s"]
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "thrombosim", *args], capture_output=True,
                          text=True, cwd=cwd, check=False, timeout=300)


def test_user_folder_is_refused_and_untouched(tmp_path):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "notes.txt").write_text("my notes")
    before = _snapshot(user)
    for extra in ([], ["--overwrite"]):
        assert main(["run", "--preset", "paper-10mm", *FAST, "-o", str(user), *extra]) == 2
    assert _snapshot(user) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]


def test_examples_folder_survives_run_into_it(tmp_path):
    """The case's own folder (a parent of the input) is never a results folder."""
    work = tmp_path / "examples"
    work.mkdir()
    for f in EXAMPLES.glob("table-profile.*"):
        (work / f.name).write_bytes(f.read_bytes())
    before = _snapshot(work)
    res = _run_cli("run", str(work / "table-profile.toml"), "-o", str(work), "--overwrite")
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and "--output" in res.stderr
    assert _snapshot(work) == before


def test_current_folder_and_file_and_unwritable_are_refused(tmp_path):
    f = tmp_path / "file.txt"
    f.write_text("keep")
    res = _run_cli("run", "--preset", "paper-10mm", *FAST, "-o", ".", cwd=tmp_path)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["file.txt"]  # no .tmp folders left
    assert main(["run", "--preset", "paper-10mm", *FAST, "-o", str(f)]) == 2
    assert main(["run", "--preset", "paper-10mm", *FAST, "-o", str(f / "sub")]) == 2
    assert f.read_text() == "keep"
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        assert main(["run", "--preset", "paper-10mm", *FAST, "-o", str(ro / "out")]) == 2


def test_refused_before_any_computation(tmp_path, monkeypatch):
    import thrombosim.simulation as simulation

    def boom(*args, **kwargs):  # pragma: no cover - must not be reached
        raise AssertionError("simulate was called")

    monkeypatch.setattr(simulation, "simulate", boom)
    user = tmp_path / "u"
    user.mkdir()
    (user / "a").write_text("x")
    assert main(["run", "--preset", "paper-10mm", "-o", str(user)]) == 2


def test_result_is_self_contained_with_umask_permissions(tmp_path):
    out = tmp_path / "res"
    old = os.umask(0o022)
    try:
        assert main(["run", str(EXAMPLES / "table-profile.toml"), *FAST, "-o", str(out),
                     "--no-figures"]) == 0
    finally:
        os.umask(old)
    assert json.loads((out / MARKER).read_text())["command"] == "run"
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert stat.S_IMODE((out / "summary.json").stat().st_mode) == 0o644
    text = (out / "case.toml").read_text()
    assert 'table = "suction_table.csv"' in text
    assert str(tmp_path) not in text and str(EXAMPLES) not in text
    moved = tmp_path / "elsewhere"
    out.rename(moved)  # the copied folder re-runs on its own
    assert main(["run", str(moved / "case.toml"), "-o", str(tmp_path / "again"),
                 "--no-figures"]) == 0
    a = json.loads((moved / "summary.json").read_text())
    b = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert a["max_von_mises_stress_kPa"] == pytest.approx(b["max_von_mises_stress_kPa"],
                                                          rel=1e-12)


def test_other_command_result_is_not_replaced(tmp_path):
    out = tmp_path / "r"
    assert main(["run", "--preset", "paper-10mm", *FAST, "-o", str(out), "--no-figures"]) == 0
    before = _snapshot(out)
    assert main(["fig13", "--set", "solver.duration=0.05 s", "-o", str(out),
                 "--overwrite"]) == 2
    assert _snapshot(out) == before


def test_summary_json_is_strict(tmp_path):
    out = tmp_path / "s"
    assert main(["run", "--preset", "paper-10mm", *FAST, "-o", str(out), "--no-figures"]) == 0
    text = (out / "summary.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
