"""Example: synthetic bench data for a joint fit of a tensile test and an aspiration test.

Writes, into a folder, a start case (a Mooney-Rivlin clot held by a press fit, its
constants and friction coefficient off the true ones), ``tensile.csv`` (force-elongation
of an 8 mm x 4 mm specimen, from the closed-form uniaxial Mooney-Rivlin law) and
``aspiration.csv`` (the clot elongation under a suction ramp up to just before the clot
dislodges, from a run of the true case), each with 1 % Gaussian noise. Then fit both:

    python examples/joint_fit.py joint-fit
    thrombosim fit joint-fit/start.toml --data joint-fit/aspiration.csv \
        --data joint-fit/tensile.csv \
        --free clot.material.c10,clot.material.c01,contact.friction_static \
        --specimen-length "8 mm" --specimen-diameter "4 mm" -o joint-fit/fit

Run: python examples/joint_fit.py [output folder]
"""

import math
import sys
from pathlib import Path

import numpy as np

import thrombosim
from thrombosim.case.casefile import case_from_dict

C10, C01, MU = 6.0, 3.0, 0.4  # true constants [kPa] and static friction coefficient [-]
SPECIMEN = (8e-3, 4e-3)  # gauge length and diameter of the tensile specimen [m]
NOISE, SEED = 0.01, 0  # noise: 1 % of each series' largest value

TRUE_CASE = {
    "clot": {"length": "10 mm", "diameter": "3 mm", "slices": 4,
             "material": {"model": "mooney-rivlin", "c10": f"{C10} kPa", "c01": f"{C01} kPa"}},
    "contact": {"model": "press-fit", "length": "6 mm", "interference": "0.4 mm",
                "friction_static": MU},
    "suction": {"pressure": "15 kPa", "profile": "ramp", "rise_time": "0.25 s"},
    "solver": {"method": "newmark", "time_step": "1 ms", "duration": "0.25 s",
               "stop_on_extraction": False},
}


def mooney_rivlin_force(stretch: np.ndarray, c10: float, c01: float, area: float
                        ) -> np.ndarray:
    """Force of an incompressible Mooney-Rivlin bar in uniaxial tension [N].

    ``F = A0 2 (lambda - lambda^-2) (C10 + C01 / lambda)`` with ``C10``, ``C01`` [Pa], the
    stretch ``lambda`` [-] and the undeformed section ``A0`` [m^2].
    """
    return area * 2.0 * (stretch - stretch ** -2) * (c10 + c01 / stretch)


def tensile_test(c10: float, c01: float, force_max: float, points: int, rng
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Forces [N] and noisy elongations [m] of the specimen, from the closed form."""
    length, diameter = SPECIMEN
    stretch = np.linspace(1.0, 6.0, 50001)
    force_grid = mooney_rivlin_force(stretch, c10 * 1e3, c01 * 1e3, math.pi * diameter ** 2 / 4)
    force = np.linspace(force_max / 10, force_max, points)
    elongation = (np.interp(force, force_grid, stretch) - 1.0) * length
    return force, elongation + NOISE * elongation.max() * rng.standard_normal(points)


def aspiration_test(case, rng) -> tuple[np.ndarray, np.ndarray]:
    """Instants [s] and noisy clot elongations [m] of a run of ``case``, every 1 ms up to
    97 % of the instant at which its distal face starts to slide."""
    r = thrombosim.simulate(case)
    slide = r.output.time[np.argmax(r.fields["face_displacement"][:, -1] > 1e-6)]
    t = np.arange(1e-3, 0.97 * slide, 1e-3)
    e = np.interp(t, r.output.time, r.fields["clot_elongation"])
    return t, e + NOISE * e.max() * rng.standard_normal(t.size)


def write(folder: Path) -> None:
    """Write ``start.toml``, ``aspiration.csv`` and ``tensile.csv`` into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(SEED)
    truth = case_from_dict(TRUE_CASE, name="joint-truth")
    t, e = aspiration_test(truth, rng)
    (folder / "aspiration.csv").write_text("time_s,clot_elongation_mm\n" + "".join(
        f"{float(a)!r},{float(b) * 1e3!r}\n" for a, b in zip(t, e, strict=True)))
    force, elong = tensile_test(C10, C01, 0.6, 60, rng)
    (folder / "tensile.csv").write_text("elongation_mm,force_N\n" + "".join(
        f"{float(b) * 1e3!r},{float(a)!r}\n" for a, b in zip(force, elong, strict=True)))
    start = thrombosim.with_overrides(truth, {
        "clot.material.c10": f"{1.6 * C10} kPa", "clot.material.c01": f"{0.6 * C01} kPa",
        "contact.friction_static": 1.4 * MU})
    (folder / "start.toml").write_text(start.to_toml())


if __name__ == "__main__":
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "joint-fit")
    write(out)
    print(f"wrote {out}/start.toml, {out}/aspiration.csv, {out}/tensile.csv; fit them with\n"
          f"  thrombosim fit {out}/start.toml --data {out}/aspiration.csv --data "
          f"{out}/tensile.csv --free clot.material.c10,clot.material.c01,"
          f"contact.friction_static --specimen-length \"8 mm\" --specimen-diameter \"4 mm\" "
          f"-o {out}/fit")
