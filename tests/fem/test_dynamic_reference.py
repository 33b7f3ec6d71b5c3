"""The shipped dynamic slide-out (``data/fem_reference/dynamic-slide-10mm``) against the chain now.

The FEM (CalculiX, coarse mesh, not re-run here) fits the paper's 10 mm clot into its artery
(0.04 mm diametral interference over the distal 6 mm, Coulomb mu = 0.4) in a static step,
then releases it and ramps the suction force on its proximal face in a ``*DYNAMIC,
EXPLICIT`` step; the clot slides out. The chain is re-run on the like-for-like case
(the deck's law, ``contact.capacity = "spatial"``, ``contact.lateral_relief = true``) with
the explicit method and with HHT-alpha (``newmark``), and the times at which the distal face
starts to slide and the proximal face passes 0.5, 1 and 2 mm are compared with the FEM's.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from thrombosim.credibility.evidence import DYNAMIC_ONSET_TOLERANCE_MS
from thrombosim.fem.reference import (
    DYNAMIC_WINDOW,
    ONSET_DISPLACEMENT,
    SLIDE_LEVELS,
    chain_slide_times,
    slide_measures,
)

FOLDER = Path(__file__).resolve().parents[2] / "src" / "thrombosim" / "data" / \
    "fem_reference" / "dynamic-slide-10mm"
KEYS = ("onset_ms", *(f"proximal_{lv * 1e3:g}mm_ms" for lv in SLIDE_LEVELS))

pytestmark = pytest.mark.skipif(not FOLDER.is_dir(), reason="dynamic reference not shipped")


def _history() -> dict[str, np.ndarray]:
    with open(FOLDER / "time_history.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows])
            for k in rows[0]}


def test_the_folder_records_its_command_and_a_finished_run():
    assert (FOLDER / "COMMAND").read_text().startswith(
        "python -m thrombosim.fem.reference dynamic-slide")
    summary = json.loads((FOLDER / "summary.json").read_text())
    assert summary["setup"]["stage"] == "dynamic"
    h = _history()
    # the FEM history covers the whole ramp from the fitted state, and the clot slid out
    # far past the compared window
    assert h["time_ms"][0] == 0.0 and h["time_ms"][-1] == pytest.approx(10.0, rel=1e-6)
    assert h["fem_proximal_mm"][0] == 0.0 and h["fem_distal_mm"][0] == 0.0
    assert h["fem_proximal_mm"][-1] > 2 * DYNAMIC_WINDOW * 1e3
    # the load is the ramp of the case: linear in time from 0
    slope = h["load_mN"][-1] / h["time_ms"][-1]
    assert np.allclose(h["load_mN"], slope * h["time_ms"], rtol=1e-4, atol=1e-6)


def test_fem_measures_are_those_of_its_history():
    """The FEM's times in ``comparison.json`` follow from its shipped history."""
    h = _history()
    fem = slide_measures(h["time_ms"] * 1e-3, h["fem_proximal_mm"] * 1e-3,
                         h["fem_distal_mm"] * 1e-3)
    shipped = json.loads((FOLDER / "comparison.json").read_text())["solutions"]["fem"]
    for key in KEYS:
        assert fem[key] == pytest.approx(shipped[key], abs=1e-9)
    assert ONSET_DISPLACEMENT < DYNAMIC_WINDOW


@pytest.mark.parametrize("method", ["explicit", "newmark"])
def test_chain_slides_out_with_the_fem(method):
    """Onset and the proximal face's passing times of the chain now within the tolerance of
    the FEM's, for both time integrators."""
    fem = json.loads((FOLDER / "comparison.json").read_text())["solutions"]["fem"]
    chain = chain_slide_times(FOLDER.name, method)
    for key in KEYS:
        assert chain[key] is not None and fem[key] is not None, key
        assert abs(chain[key] - fem[key]) <= DYNAMIC_ONSET_TOLERANCE_MS, (key, chain[key],
                                                                          fem[key])


def test_explicit_and_newmark_agree():
    """The two integrators of the chain give the same slide-out to a small fraction of the
    FEM tolerance (their own time-discretisation error)."""
    a = chain_slide_times(FOLDER.name, "explicit")
    b = chain_slide_times(FOLDER.name, "newmark")
    for key in KEYS:
        assert abs(a[key] - b[key]) <= 0.2 * DYNAMIC_ONSET_TOLERANCE_MS, key
