"""Bonded stage, like for like: FEM (CalculiX) vs the chain model (thrombosim.simulate).

Issue 4 targets: elongation within 10 %, peak von Mises stress away from the bonded edge
within 15 %. The paper's clot at its 30 kPa suction with the Mooney-Rivlin constants read
as kPa stretches the 4 mm free length about 3.2 times, so this also checks the finite-strain
law of the chain (uniaxial incompressible Mooney-Rivlin) against the 3D solid.
"""

from __future__ import annotations

import json
import shutil

import pytest

import thrombosim.cli
from thrombosim.fem.compare import compare_run
from thrombosim.fem.options import FemSetup
from thrombosim.fem.pipeline import run_fem
from thrombosim.fem.reference import paper_case

pytestmark = [pytest.mark.fem,
              pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX not installed")]


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fem") / "bonded"
    run_fem(paper_case("10 mm"), FemSetup(mesh="coarse", threads=2, timeout=120.0), out)
    return out


def test_coarse_bonded_agrees_with_chain(coarse_run):
    cmp = compare_run(coarse_run)
    rows = {r["quantity"]: r for r in cmp["rows"]}
    el = rows["elongation at peak load"]
    vm = rows["peak von Mises away from bonded edge"]
    # measured on this mesh: +0.8 % and +5.7 % (medium mesh +2.2 % and +0.8 %)
    assert abs(el["fem_vs_chain"]) < 0.10
    assert abs(vm["fem_vs_chain"]) < 0.15
    assert el["chain"] > 8.0  # large strain: lambda ~ 3.2 over 4 mm
    assert (coarse_run / "comparison.csv").exists()
    assert json.loads((coarse_run / "comparison.json").read_text())["chain_slices"] >= 40


def test_result_folder_contents(coarse_run):
    names = {p.name for p in coarse_run.iterdir()}
    assert {"summary.json", "history.csv", "axis_stress.csv", "case.toml", "clot.vtu",
            "ccx"} <= names
    meshio = pytest.importorskip("meshio")
    m = meshio.read(coarse_run / "clot.vtu")
    assert m.cells[0].type == "tetra10" and "displacement_m" in m.point_data
    s = json.loads((coarse_run / "summary.json").read_text())
    assert s["final_reaction_N"] == pytest.approx(s["final_force_N"], rel=1e-5)


def test_cli_fem_and_compare(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(thrombosim.cli, "EXTENSIONS", ["thrombosim.fem.cli"])
    case = tmp_path / "clot.toml"
    case.write_text(paper_case("10 mm").to_toml())
    out = tmp_path / "fem"
    rc = thrombosim.cli.main(["fem", str(case), "--mesh", "coarse", "--load-scale", "0.1",
                              "--output-points", "2", "-o", str(out), "--compare"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "elongation at peak load" in text and "C3D10" in text
    assert (out / "comparison.png").exists()
    # an existing folder is refused with a message naming --overwrite (exit code 2)
    rc = thrombosim.cli.main(["fem", str(case), "--mesh", "coarse", "-o", str(out)])
    assert rc == 2 and "--overwrite" in capsys.readouterr().err
