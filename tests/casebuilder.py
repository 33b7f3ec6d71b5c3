"""Test helpers: small cases built from a base mapping with dotted overrides."""

from __future__ import annotations

import copy

from thrombosim.case.casefile import apply_overrides, case_from_dict

# A linear clot clamped at its distal face (bonded, contact length 0), constant load.
BASE = {
    "clot": {"length": "10 mm", "diameter": "3 mm", "slices": 10, "density": "1050 kg/m^3",
             "poisson_ratio": 0.0,
             "material": {"model": "linear", "youngs_modulus": "100 kPa"}},
    "contact": {"model": "bonded", "length": "0 mm"},
    "suction": {"pressure": "10 kPa", "profile": "constant"},
    "solver": {"method": "quasi-static", "time_step": "1 ms", "duration": "10 ms"},
}


def make_case(overrides: dict | None = None, base: dict | None = None):
    """A validated case: BASE (or ``base``) with dotted-key overrides."""
    data = copy.deepcopy(base or BASE)
    if overrides:
        data = apply_overrides(data, overrides)
    return case_from_dict(data, name="test")
