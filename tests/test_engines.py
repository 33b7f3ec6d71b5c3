"""The engine adapters: missing pieces named up front, runs bounded in time, logs kept."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from thrombosim.engines import import_optional, log_tail, require_executable, run_logged
from thrombosim.errors import ExternalToolError


def test_missing_package_names_the_extra():
    with pytest.raises(ExternalToolError) as err:
        import_optional("no_such_package_xyz", "fem")
    assert "thrombosim[fem]" in str(err.value) and err.value.exit_code == 4
    assert import_optional("json", "fem").dumps([1]) == "[1]"


def test_missing_program_names_what_to_install():
    with pytest.raises(ExternalToolError) as err:
        require_executable("no-such-program-xyz", "apt-get install xyz")
    assert "apt-get install xyz" in str(err.value)
    assert Path(require_executable("sh", "")).is_file()


def test_run_logged_keeps_the_log_and_reports_failures(tmp_path):
    log = tmp_path / "ok.log"
    out = run_logged([sys.executable, "-c", "print('hello')"], log, timeout=60, tool="py")
    assert out.returncode == 0 and "hello" in log.read_text() and out.tail == "hello"
    with pytest.raises(ExternalToolError) as err:
        run_logged([sys.executable, "-c", "import sys; print('boom'); sys.exit(3)"],
                   tmp_path / "bad.log", timeout=60, tool="py")
    assert "exit code 3" in str(err.value) and "boom" in err.value.output_tail
    with pytest.raises(ExternalToolError) as err:
        run_logged([sys.executable, "-c", "print('FATAL ERROR here')"], tmp_path / "m.log",
                   timeout=60, tool="py", fatal_markers=("fatal error",))
    assert "fatal error" in str(err.value)
    with pytest.raises(ExternalToolError) as err:
        run_logged([sys.executable, "-c", "import time; time.sleep(30)"], tmp_path / "t.log",
                   timeout=0.5, tool="py")
    assert "timeout of 0.5 s" in str(err.value)


def test_log_tail_of_a_file_and_of_a_text(tmp_path):
    f = tmp_path / "x.log"
    f.write_text("\n".join(str(i) for i in range(100)) + "\n")
    assert log_tail(f, 3) == "97\n98\n99"
    assert log_tail("a\nb\nc\n", 2) == "b\nc"
    assert log_tail(tmp_path / "missing.log") == ""


def test_gmsh_session_sets_its_options_and_always_finalizes():
    """The model and options are set inside the block; gmsh is finalised after it, also
    when the block raises."""
    gmsh = pytest.importorskip("gmsh")
    from thrombosim.engines import gmsh_session

    with gmsh_session("fem", "probe", {"General.NumThreads": 1}) as g:
        assert g.isInitialized() == 1
        assert g.model.getCurrent() == "probe"
        assert g.option.getNumber("General.Terminal") == 0
        assert g.option.getNumber("General.NumThreads") == 1
    assert gmsh.isInitialized() == 0
    with pytest.raises(RuntimeError, match="inside"):
        with gmsh_session("fem", "probe"):
            raise RuntimeError("inside")
    assert gmsh.isInitialized() == 0
