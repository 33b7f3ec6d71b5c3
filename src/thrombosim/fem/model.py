"""Engine-level FEM model: what goes into a CalculiX deck, in SI, independent of the case.

:class:`FemModel` holds the meshed geometry, the clot materials by axial zone, the artery,
the stage (``bonded``, ``contact``, ``dynamic``), the load (a fixed-direction axial force
and an optional torque on the proximal face) and the incrementation. It is built from a
core :class:`~thrombosim.case.casefile.Case` by :func:`thrombosim.fem.case_model.model_from_case`
or directly (tests, studies). Everything is SI [m, N, Pa, kg/m^3, s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from thrombosim.errors import ParameterError
from thrombosim.fem.mesh import MeshGeometry
from thrombosim.model.geometry import circle_area

STAGES = ("bonded", "contact", "dynamic")

#: How the bonded stage holds the clot: ``lateral`` fixes the lateral surface of the
#: distal contact length (tied to a rigid artery), ``distal-face`` clamps the distal face
#: (contact length 0, as the chain's clamp), ``roller`` lets the distal face slide in its
#: plane (axial displacement 0, rigid-body modes removed): pure uniaxial tension, the
#: analytic check F L / (E A).
HOLDS = ("lateral", "distal-face", "roller")


@dataclass(frozen=True)
class HyperelasticMaterial:
    """Mooney-Rivlin solid (CalculiX ``*HYPERELASTIC, MOONEY-RIVLIN``).

    Strain energy W = C10 (I1' - 3) + C01 (I2' - 3) + (J - 1)^2 / D1, with the deviatoric
    invariants I1', I2' [Abaqus/CalculiX convention]. Small-strain moduli:
    shear modulus mu = 2 (C10 + C01), bulk modulus K = 2 / D1, and E = 6 (C10 + C01) in the
    incompressible limit.

    Attributes
    ----------
    c10, c01 : float
        Mooney-Rivlin constants [Pa]. ``c01 = 0`` is neo-Hookean.
    poisson_ratio : float
        Small-strain Poisson ratio that fixes D1 [-].
    density : float
        Mass density [kg/m^3].
    """

    c10: float
    c01: float
    poisson_ratio: float = 0.49
    density: float = 1050.0

    def __post_init__(self) -> None:
        if not self.c10 + self.c01 > 0 or self.c10 < 0:
            raise ParameterError("material.c10", self.c10, "C10 >= 0 and C10 + C01 > 0")
        if not 0 <= self.poisson_ratio < 0.5:
            raise ParameterError("material.poisson_ratio", self.poisson_ratio, "0 <= nu < 0.5")

    @property
    def shear_modulus(self) -> float:
        """Initial shear modulus mu = 2 (C10 + C01) [Pa]."""
        return 2.0 * (self.c10 + self.c01)

    @property
    def bulk_modulus(self) -> float:
        """Initial bulk modulus K = 2 mu (1 + nu) / (3 (1 - 2 nu)) [Pa]."""
        nu = self.poisson_ratio
        return 2.0 * self.shear_modulus * (1 + nu) / (3 * (1 - 2 * nu))

    @property
    def d1(self) -> float:
        """Compressibility D1 = 2 / K [1/Pa]."""
        return 2.0 / self.bulk_modulus

    @property
    def youngs_modulus(self) -> float:
        """Initial Young's modulus 2 mu (1 + nu) [Pa] (-> 6 (C10 + C01) as nu -> 0.5)."""
        return 2.0 * self.shear_modulus * (1 + self.poisson_ratio)


@dataclass(frozen=True)
class ElasticMaterial:
    """Linear isotropic solid (CalculiX ``*ELASTIC``).

    Attributes
    ----------
    youngs_modulus : float
        Young's modulus [Pa].
    poisson_ratio : float
        Poisson ratio [-].
    density : float
        Mass density [kg/m^3].
    """

    youngs_modulus: float
    poisson_ratio: float = 0.45
    density: float = 1050.0

    def __post_init__(self) -> None:
        if not self.youngs_modulus > 0:
            raise ParameterError("material.youngs_modulus", self.youngs_modulus, "> 0 Pa")
        if not 0 <= self.poisson_ratio < 0.5:
            raise ParameterError("material.poisson_ratio", self.poisson_ratio, "0 <= nu < 0.5")


@dataclass(frozen=True)
class MaterialZone:
    """A clot material over an axial range x0 <= x <= x1 of the FEM axis [m].

    The FEM axis has the distal face at x = 0 and the proximal (loaded) face at x = L.
    """

    material: HyperelasticMaterial | ElasticMaterial
    x0: float
    x1: float


@dataclass(frozen=True)
class Incrementation:
    """Automatic incrementation of a CalculiX step, as fractions of the step time.

    Attributes
    ----------
    initial : float
        First increment (fraction of the step) [-].
    maximum : float
        Largest increment (fraction of the step) [-].
    minimum : float
        Smallest increment before CalculiX gives up (fraction of the step) [-].
    max_increments : int
        Increment limit of the step (``INC=``); bounds the run besides the timeout.
    """

    initial: float = 0.05
    maximum: float = 0.1
    minimum: float = 1e-5
    max_increments: int = 300

    def __post_init__(self) -> None:
        if not 0 < self.minimum <= self.initial <= self.maximum <= 1:
            raise ParameterError("fem.increments", (self.initial, self.maximum),
                                 "0 < minimum <= initial <= maximum <= 1")


@dataclass(frozen=True)
class FemModel:
    """Everything a CalculiX deck needs, in SI.

    Attributes
    ----------
    geometry : MeshGeometry
        Clot (and artery) dimensions [m].
    zones : tuple of MaterialZone
        Clot materials along the axis; must cover [0, L].
    stage : str
        ``bonded`` (lateral surface of the distal contact length fixed, quasi-static),
        ``contact`` (interference fit with Coulomb friction in the artery, quasi-static) or
        ``dynamic`` (as ``contact`` with inertia, ``*DYNAMIC``).
    force : float
        Final total axial force on the proximal face, fixed direction +x [N].
    pull : float
        Contact stages: if > 0, the proximal face is driven axially by this displacement
        (displacement control, ramped) instead of the force; the reaction of the face is
        the force needed to slide the clot. Robust at slip, where a force-controlled
        quasi-static step has no equilibrium [m].
    torque : float
        Final torque about the axis on the proximal face (shear traction tau = T r / J)
        [N m].
    artery : ElasticMaterial or None
        Artery wall (contact stages).
    interference : float
        Radial interference between clot and artery (overclosure) [m].
    friction : float
        Coulomb friction coefficient [-].
    contact_stiffness : float
        Penalty stiffness of the pressure-overclosure law [Pa/m].
    step_time : float
        Duration of the load ramp [s]; the load rises linearly from 0 to 1 over it
        (``*AMPLITUDE``). For the quasi-static stages it only labels the increments.
    fit_fraction : float
        Contact stages: fraction of the step during which the fit settles before the load
        ramps up [-].
    increments : Incrementation
        Automatic incrementation of the step.
    output_points : int
        Number of equally spaced step times at which results are printed.
    """

    geometry: MeshGeometry
    zones: tuple[MaterialZone, ...]
    stage: str = "bonded"
    hold: str = "lateral"
    force: float = 0.0
    pull: float = 0.0
    torque: float = 0.0
    artery: ElasticMaterial | None = None
    interference: float = 0.0
    friction: float = 0.0
    contact_stiffness: float = 5e9
    step_time: float = 1.0
    fit_fraction: float = 0.2
    increments: Incrementation = Incrementation()
    output_points: int = 10

    def __post_init__(self) -> None:
        if self.stage not in STAGES:
            raise ParameterError("fem.stage", self.stage, "one of " + ", ".join(STAGES))
        if self.hold not in HOLDS:
            raise ParameterError("fem.hold", self.hold, "one of " + ", ".join(HOLDS))
        if self.stage == "bonded" and self.hold == "lateral" and (
                self.geometry.contact_length <= 0):
            raise ParameterError("contact.length", 0.0, "> 0 for a lateral hold (or use "
                                 "hold 'distal-face')")
        if not self.zones:
            raise ParameterError("fem.zones", self.zones, "at least one material zone")
        if self.stage != "bonded" and (self.artery is None
                                       or self.geometry.artery_outer_diameter is None):
            raise ParameterError("fem.stage", self.stage, "bonded, unless an artery is given")
        if not (math.isfinite(self.force) and math.isfinite(self.torque)):
            raise ParameterError("fem.force", self.force, "a finite force and torque")
        if self.pull < 0 or (self.pull > 0 and self.stage == "bonded"):
            raise ParameterError("fem.pull", self.pull, ">= 0, and 0 for the bonded stage")
        if not 1 <= self.output_points <= 200:
            raise ParameterError("fem.output_points", self.output_points, "1..200")
        if not 0 <= self.fit_fraction < 1:
            raise ParameterError("fem.fit_fraction", self.fit_fraction, "0 <= value < 1")

    @property
    def free_length(self) -> float:
        """Clot length outside the held distal length [m]: L - L_c (lateral hold) or L."""
        if self.stage == "bonded" and self.hold == "lateral":
            return self.geometry.clot_length - self.geometry.contact_length
        return self.geometry.clot_length

    @property
    def section_area(self) -> float:
        """Undeformed clot cross-section pi d^2 / 4 [m^2]."""
        return circle_area(self.geometry.clot_diameter)

    def load_start(self) -> float:
        """Step time at which the load starts rising [s] (after the fit, if any)."""
        return 0.0 if self.stage == "bonded" else self.fit_fraction * self.step_time
