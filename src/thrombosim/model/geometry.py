"""Small geometric helpers shared by the physics modules."""

from __future__ import annotations

import math


def circle_area(diameter: float) -> float:
    """Area of a circle of the given diameter, pi d^2 / 4 [m^2]."""
    return math.pi * diameter * diameter / 4.0
