"""CalculiX adapter errors: missing executable, failed run with output tail, no half output."""

from __future__ import annotations

import pytest

import thrombosim.fem.pipeline as pipeline
from thrombosim.errors import ExternalToolError, OutputPathError
from thrombosim.fem.options import FemSetup
from thrombosim.fem.runner import find_ccx, run_ccx

#: runs CalculiX: skipped without ccx, gmsh or meshio (conftest)
needs_ccx = pytest.mark.fem


def test_missing_ccx_names_the_package(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ExternalToolError, match="calculix-ccx") as err:
        find_ccx()
    assert err.value.tool == "ccx"
    with pytest.raises(ExternalToolError, match="calculix-ccx"):
        run_ccx(tmp_path / "x.inp")


@needs_ccx
def test_failed_run_carries_output_tail(tmp_path):
    deck = tmp_path / "bad.inp"
    deck.write_text("*NODE\n1,0,0,0\n2,1,0,0\n3,0,1,0\n4,0,0,1\n"
                    "*ELEMENT,TYPE=C3D4,ELSET=E\n1,1,2,3,4\n*STEP\n*STATIC\n*END STEP\n")
    with pytest.raises(ExternalToolError) as err:
        run_ccx(deck, threads=1, timeout=60)
    assert "no material" in err.value.output_tail
    assert "last lines of output" in str(err.value)


@needs_ccx
def test_failed_run_leaves_no_result_folder(tmp_path, monkeypatch, mr_model):
    def broken_deck(mesh, model, path, title="", **kw):
        path.write_text("*NODE\n1,0,0,0\n*STEP\n*STATIC\n*END STEP\n")
        return path

    monkeypatch.setattr(pipeline, "write_deck", broken_deck)
    out = tmp_path / "fem"
    setup = FemSetup(mesh="coarse", threads=1, timeout=60.0)
    with pytest.raises(ExternalToolError) as err:
        pipeline.run_fem(None, setup, out, model=mr_model)
    assert err.value.output_tail
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # the temporary sibling is gone too


def test_existing_output_folder_is_kept(tmp_path, mr_model, monkeypatch):
    def no_meshing(*args, **kwargs):
        raise AssertionError("meshed before the output folder was checked")

    monkeypatch.setattr(pipeline, "build_mesh", no_meshing)
    out = tmp_path / "fem"
    out.mkdir()
    (out / "notes.txt").write_bytes(b"mine")
    with pytest.raises(OutputPathError, match="thrombosim did not write"):
        pipeline.run_fem(None, FemSetup(), out, model=mr_model)
    with pytest.raises(OutputPathError):
        pipeline.run_fem(None, FemSetup(), out, overwrite=True, model=mr_model)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert (out / "notes.txt").read_bytes() == b"mine"
