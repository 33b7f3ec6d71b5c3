"""Comparison tables from stored FEM summaries (no CalculiX needed)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from thrombosim.case.casefile import with_overrides
from thrombosim.fem.case_model import (
    chain_materials,
    fem_material,
    lame_resistive_force,
    like_for_like_case,
    model_from_case,
)
from thrombosim.fem.compare import compare_run, format_table, write_comparison
from thrombosim.fem.model import ElasticMaterial, HyperelasticMaterial
from thrombosim.fem.options import FemSetup
from thrombosim.fem.reference import paper_case
from thrombosim.model.contact import press_fit_pressure


def test_contact_comparison_uses_the_chain_lame_force(tmp_path):
    case = with_overrides(paper_case("10 mm"), {"contact.model": "press-fit"})
    (tmp_path / "case.toml").write_text(case.to_toml())
    summary = {"stage": "contact", "element_size_mm": 1.0, "nodes": 10, "elements": 2,
               "ccx_time_s": 1.0, "max_pull_force_N": 0.01,
               "mean_contact_pressure_from_slide_kPa": 0.44, "setup": {"stage": "contact"}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    cmp = compare_run(tmp_path)
    row = cmp["rows"][0]
    # hand computation: Lame with the clot's small-strain E = 6 (C10 + C01)
    p = press_fit_pressure(0.04e-3, 3e-3, 5e-3, 0.11e6, 0.45, 39e3, 0.49)
    assert row["chain"] == pytest.approx(0.4 * p * math.pi * 3e-3 * 6e-3, rel=1e-4)
    assert row["fem_vs_chain"] == pytest.approx(0.01 / row["chain"] - 1, rel=1e-4)
    assert lame_resistive_force(case)["pressure_Pa"] == pytest.approx(p)
    assert "resistive" in format_table(cmp)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml", "summary.json"]  # read
    written = write_comparison(cmp, tmp_path)
    assert [p.name for p in written] == ["comparison.json", "comparison.csv"]
    assert json.loads(written[0].read_text())["fem_dir"] == tmp_path.name


def test_paper_readings_and_linear_mapping():
    case = paper_case("10 mm")
    for reading, factor in (("paper-kPa", 1e3), ("paper-MPa", 1e6)):
        m = model_from_case(case, FemSetup(material=reading)).zones[0].material
        assert (m.c10, m.c01) == (4 * factor, 2.5 * factor)
    lin = with_overrides(case, {"clot.material.model": "linear",
                                "clot.material.youngs_modulus": "60 kPa",
                                "clot.material.c10": None, "clot.material.c01": None})
    nh = model_from_case(lin, FemSetup()).zones[0].material
    assert isinstance(nh, HyperelasticMaterial)
    assert nh.c10 == pytest.approx(60e3 / 6) and nh.c01 == 0.0  # C10 + C01 = E / 6
    el = model_from_case(lin, FemSetup(linear_as="elastic")).zones[0].material
    assert isinstance(el, ElasticMaterial) and el.youngs_modulus == pytest.approx(60e3)


def test_load_and_geometry_from_case():
    case = with_overrides(paper_case("10 mm"), {"contact.model": "press-fit",
                                                "suction.torsion_ratio": 0.5})
    model = model_from_case(case, FemSetup(stage="contact"))
    area = math.pi * 1.5e-3 ** 2
    assert model.force == pytest.approx(30e3 * area)
    assert model.torque == pytest.approx(0.5 * model.force * 1.5e-3)  # T = ratio F r
    assert model.interference == pytest.approx(0.02e-3)  # diametral 0.04 mm -> radial
    assert model.friction == 0.4 and model.artery.youngs_modulus == pytest.approx(0.11e6)
    assert model.geometry.artery_outer_diameter == pytest.approx(5e-3)
    assert model.pull == pytest.approx(0.5e-3)


def test_two_materials_map_to_the_fem_axis():
    case = with_overrides(paper_case("10 mm"), {})
    data = case.to_dict()
    data["clot"]["material"] = [
        {"model": "mooney-rivlin", "c10": "4 kPa", "c01": "2.5 kPa", "end": "4 mm"},
        {"model": "linear", "youngs_modulus": "100 kPa", "start": "4 mm"}]
    from thrombosim.case.casefile import case_from_dict

    two = case_from_dict(data)
    zones = model_from_case(two, FemSetup()).zones
    # case positions are from the proximal face; the FEM axis starts at the distal face
    assert (zones[0].x0, zones[0].x1) == pytest.approx((6e-3, 10e-3))
    assert (zones[1].x0, zones[1].x1) == pytest.approx((0.0, 6e-3))


def test_like_for_like_chain_case():
    chain = like_for_like_case(paper_case("10 mm"), FemSetup(material="paper-kPa"))
    assert chain.contact.model == "bonded" and chain.solver.method == "quasi-static"
    assert chain.clot.section == "incompressible"
    n, L = chain.clot.slices, chain.clot.length
    assert n >= 40 and (6e-3 * n / L) == pytest.approx(round(6e-3 * n / L))


def test_fem_material_maps_only_mooney_rivlin_directly():
    case = paper_case("10 mm")
    assert fem_material(case.materials[0]) == pytest.approx((4e3, 2.5e3))
    lin = with_overrides(case, {"clot.material.model": "linear",
                                "clot.material.youngs_modulus": "60 kPa",
                                "clot.material.c10": None, "clot.material.c01": None})
    assert fem_material(lin.materials[0]) is None


def test_like_for_like_chain_keeps_a_per_spring_modulus():
    # a paper spring K over the case's slices l0 = L / 6 is E0 = K l0 / A0 = 106 kPa; the
    # like-for-like chain (more slices) must keep that modulus, not the spring K
    case = with_overrides(paper_case("10 mm"), {
        "clot.slices": 6, "clot.material.model": "paper-spring",
        "clot.material.stiffness": "0.45 N/mm", "clot.material.c10": None,
        "clot.material.c01": None})
    e0 = 0.45e3 * (10e-3 / 6) / (math.pi * 1.5e-3 ** 2)
    fem = model_from_case(case, FemSetup()).zones[0].material
    assert 6 * (fem.c10 + fem.c01) == pytest.approx(e0, rel=1e-9)
    chain = like_for_like_case(case, FemSetup())
    (m,) = chain.materials
    assert (m.model, m.c10, m.c01) == ("mooney-rivlin", fem.c10, fem.c01)
    assert chain.clot.slices >= 40
    (el,) = chain_materials(case, FemSetup(linear_as="elastic"))
    assert el.model == "linear" and el.youngs_modulus == pytest.approx(e0, rel=1e-9)


REFERENCE = Path(__file__).resolve().parents[2] / "src" / "thrombosim" / "data" / \
    "fem_reference"


@pytest.mark.skipif(not (REFERENCE / "contact-slide-10mm").is_dir(),
                    reason="stored contact reference missing")
def test_stored_contact_slide_reaches_a_sliding_plateau(tmp_path):
    # data: python -m thrombosim.fem.reference contact-slide --length "10 mm" (COMMAND file)
    src = REFERENCE / "contact-slide-10mm"
    assert (src / "COMMAND").read_text().startswith("python -m thrombosim.fem.reference")
    shutil.copytree(src, tmp_path / "run")
    cmp = compare_run(tmp_path / "run")
    s = json.loads((src / "summary.json").read_text())
    pull = np.array(s["pull_force_N"])
    # the clot slides: the pull force is flat over the last half of the pull (Coulomb)
    assert np.ptp(pull[len(pull) // 2:]) < 0.01 * pull.max()
    assert cmp["fem_dir"] == "run"
    row = cmp["rows"][0]
    assert row["fem"] == pytest.approx(pull.max())
    # the chain's Lame force is the same hand computation as above
    assert row["chain"] == pytest.approx(s["lame_resistive_force_N"], rel=1e-6)
