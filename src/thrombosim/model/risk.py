"""Fragmentation risk and extraction outcome from the stresses of every slice and instant.

The criterion is a von Mises stress limit chosen by the user (default: the paper's
thrombus "yield" of 0.4 MPa, Table 3) and optionally a strain limit. Real clots break far
lower (fracture toughness ~2-16 J/m^2, tensile failure of clot analogs in the tens of kPa),
so stresses of 0.1 MPa and more are flagged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HIGH_STRESS = 1e5  # [Pa] above this a clot stress is a red flag


@dataclass(frozen=True)
class FragmentationAssessment:
    """Whether and where the clot reaches its failure criterion.

    Attributes
    ----------
    fragmentation : bool
        True if the von Mises stress (or the strain) reached its limit.
    time, slice_index : float or None, int or None
        First instant [s] and slice (0 = proximal) where it did.
    safety_factor : float
        stress limit / max von Mises stress (inf for an unloaded clot).
    criterion : str
        ``stress`` or ``strain``: what triggered first (empty if nothing).
    """

    fragmentation: bool
    time: float | None
    slice_index: int | None
    safety_factor: float
    criterion: str


def assess_fragmentation(time: np.ndarray, von_mises: np.ndarray, strain: np.ndarray,
                         stress_limit: float, strain_limit: float | None = None
                         ) -> FragmentationAssessment:
    """First exceedance of the stress (and strain) limit over (time, slice) arrays.

    Parameters
    ----------
    time : ndarray (n,)
        Instants [s].
    von_mises, strain : ndarray (n, N)
        Von Mises stress [Pa] and engineering strain [-] of every slice.
    stress_limit : float
        Fragmentation stress [Pa].
    strain_limit : float, optional
        Fragmentation strain [-].

    Returns
    -------
    FragmentationAssessment
        Whether and when (time [s], slice) a limit was first reached, the criterion, and the
        safety factor stress_limit / peak von Mises stress [-].
    """
    peak = float(np.max(von_mises)) if von_mises.size else 0.0
    safety = stress_limit / peak if peak > 0 else float("inf")
    hit = von_mises >= stress_limit
    crit = "stress"
    if strain_limit is not None:
        hit_strain = strain >= strain_limit
        first_s = np.argmax(hit.any(axis=1)) if hit.any() else np.inf
        first_e = np.argmax(hit_strain.any(axis=1)) if hit_strain.any() else np.inf
        if first_e < first_s:
            crit = "strain"
        hit = hit | hit_strain
    if not hit.any():
        return FragmentationAssessment(False, None, None, safety, "")
    row = int(np.argmax(hit.any(axis=1)))
    col = int(np.argmax(hit[row]))
    return FragmentationAssessment(True, float(time[row]), col, safety, crit)
