import pytest
from casebuilder import make_case

from thrombosim import load_case, preset_names, with_overrides
from thrombosim.case.casefile import case_reference, parse_override
from thrombosim.errors import ParameterError


@pytest.mark.parametrize("overrides, field", [
    ({"clot.poisson_ratio": 0.5}, "clot.poisson_ratio"),
    ({"clot.slices": 0}, "clot.slices"),
    ({"clot.slices": 2.5}, "clot.slices"),
    ({"clot.length": "-1 mm"}, "clot.length"),
    ({"clot.length": "1 kg"}, "clot.length"),
    ({"clot.colour": "red"}, "clot.colour"),
    ({"contact.model": "press-fit", "contact.length": "20 mm"}, "contact.length"),
    ({"contact.model": "resistive-force", "contact.length": "5 mm"}, "contact.resistive_force"),
    ({"suction.pressure": "-120 kPa"}, "suction.pressure"),
    ({"suction.profile": "table"}, "suction.table"),
    ({"suction.loaded_area": "catheter-lumen"}, "suction.catheter_inner_diameter"),
    ({"solver.method": "rk4"}, "solver.method"),
    ({"solver.time_step": "1 s", "solver.duration": "0.5 s"}, "solver.time_step"),
    ({"clot.material.model": "mooney-rivlin"}, "clot.material.c10"),
    ({"clot.material.end": "5 mm"}, "clot.material"),
    ({"clot.damping": "1 N*s/m", "clot.damping_ratio": 0.1}, "clot.damping_ratio"),
])
def test_bad_input_names_the_field(overrides, field):
    with pytest.raises(ParameterError) as info:
        make_case(overrides)
    assert info.value.field.startswith(field)
    assert "allowed" in str(info.value)


def test_suction_sign_convention_gauge_and_magnitude_agree():
    a = make_case({"suction.pressure": "-86.8 kPa"})
    b = make_case({"suction.pressure": "86.8 kPa"})
    assert a.suction.pressure == b.suction.pressure == pytest.approx(86.8e3)
    c = make_case({"suction.pressure": "-25.6 inHg"})
    assert c.suction.pressure == pytest.approx(86.69e3, rel=1e-3)


def test_materials_along_the_clot():
    case = make_case({"clot.material": [
        {"model": "linear", "youngs_modulus": "50 kPa", "end": "4 mm"},
        {"model": "linear", "youngs_modulus": "200 kPa", "start": "4 mm"}]})
    assert len(case.materials) == 2
    with pytest.raises(ParameterError, match="without gaps"):
        make_case({"clot.material": [
            {"model": "linear", "youngs_modulus": "50 kPa", "end": "4 mm"},
            {"model": "linear", "youngs_modulus": "200 kPa", "start": "5 mm"}]})


def test_table_material_validation():
    with pytest.raises(ParameterError, match="stress_unit"):
        make_case({"clot.material": {"model": "table", "strain": [0.1, 0.2],
                                     "stress": [1, 2]}})
    with pytest.raises(ParameterError, match="increasing"):
        make_case({"clot.material": {"model": "table", "strain": [0.2, 0.1],
                                     "stress": [1, 2], "stress_unit": "kPa"}})


def test_unknown_preset_lists_valid_ones():
    with pytest.raises(ParameterError) as info:
        load_case("paper-99mm")
    for name in preset_names():
        assert name in str(info.value)


def test_overrides_and_round_trip():
    case = load_case("paper-10mm", ["suction.pressure=60 kPa", "clot.slices=20"])
    assert case.suction.pressure == pytest.approx(6e4)
    assert case.clot.slices == 20
    again = with_overrides(case, {})
    assert again == case
    assert parse_override("solver.substep=false") == ("solver.substep", False)
    assert parse_override('suction.pressure="60 kPa"') == ("suction.pressure", "60 kPa")


def test_reference_covers_every_section():
    keys = [row[0] for row in case_reference()]
    for section in ("clot.", "clot.material.", "contact.", "suction.", "solver.", "failure."):
        assert any(k.startswith(section) for k in keys)
