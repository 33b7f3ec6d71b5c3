"""Press fit of the clot in the artery (Lame) and the friction it can hold.

References
----------
Shigley's Mechanical Engineering Design, press and shrink fits (thick-walled cylinders):
``p = delta / ( (d/E_o) ((d_o^2 + d^2)/(d_o^2 - d^2) + nu_o) + (d/E_i) ((d^2 + d_i^2)/(d^2 - d_i^2)
- nu_i) )`` with delta the diametral interference. The seed paper's Eq. 23 prints ``+ nu_i``
and a numerator ``b`` (typos, PHYSICS.md 4); for a solid clot (d_i = 0) the inner term is
``(d/E_i)(1 - nu_i)``.
"""

from __future__ import annotations

import math

from thrombosim.errors import ParameterError


def press_fit_pressure(interference: float, diameter: float, outer_diameter: float,
                       outer_modulus: float, outer_poisson: float, inner_modulus: float,
                       inner_poisson: float, convention: str = "diametral") -> float:
    """Contact pressure of a solid cylinder press-fitted into a tube (Lame) [Pa].

    Parameters
    ----------
    interference : float
        Interference delta [m]; its meaning is set by ``convention``.
    diameter : float
        Nominal contact diameter d (clot diameter) [m].
    outer_diameter : float
        Outer diameter d_o of the tube (artery) [m].
    outer_modulus, outer_poisson : float
        Young's modulus [Pa] and Poisson ratio of the tube.
    inner_modulus, inner_poisson : float
        Young's modulus [Pa] and Poisson ratio of the solid cylinder (clot).
    convention : {"diametral", "radial"}
        ``delta`` is the excess of diameter, or of radius (then it is doubled).

    Returns
    -------
    float
        Contact pressure p [Pa].
    """
    if convention not in ("diametral", "radial"):
        raise ParameterError("contact.interference_convention", convention,
                             "'diametral' or 'radial'")
    if outer_diameter <= diameter:
        raise ParameterError("contact.artery_outer_diameter", outer_diameter,
                             f"> clot diameter {diameter}")
    delta = interference * (2.0 if convention == "radial" else 1.0)
    d, do = diameter, outer_diameter
    outer = (d / outer_modulus) * ((do**2 + d**2) / (do**2 - d**2) + outer_poisson)
    inner = (d / inner_modulus) * (1.0 - inner_poisson)
    return delta / (outer + inner)


def friction_per_length(pressure: float, diameter: float, coefficient: float) -> float:
    """Friction force per unit contact length, mu p pi d [N/m]."""
    return coefficient * pressure * math.pi * diameter


def resistive_force(pressure: float, diameter: float, coefficient: float,
                    contact_length: float) -> float:
    """Static resistive force of the press fit, mu p pi d L_c [N]."""
    return friction_per_length(pressure, diameter, coefficient) * contact_length


def overlap_length(lo: float, hi: float, zone_end: float, shift: float) -> float:
    """Length of ``[lo + shift, hi + shift]`` inside the contact zone ``[0, zone_end]`` [m]."""
    return max(0.0, min(hi + shift, zone_end) - max(lo + shift, 0.0))
