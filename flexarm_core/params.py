"""Physical and controller parameters, with the paper's platform (section 4.1) as defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .adaptive import AdaptiveParams
from .fields import ScenarioError, spec

DISCRETIZATIONS = ("tustin", "zoh", "foh", "backward_diff", "euler")


@dataclass(frozen=True)
class PlantParams:
    """The true arm: DC motor with gear, massless flexible beam, tip mass.

    The bounds are physical (a 0.1 g tip, a 1 cm beam, ...): they keep every model the
    one-mode arm of the paper and its numerics finite.

    Parameters
    ----------
    tip_mass : float
        Tip load m [kg]; the controller does not know it.
    coulomb_friction : float
        Coulomb friction Gc on the motor shaft [N m] (an assumption: the paper does not report it).
    stiffness : float
        Beam stiffness c = 3 EI / L [N m]. The paper prints EI = 0.260 N m^2, which gives
        c = 1.56, but uses c = 1.585 (and omega_0 = 14.54 rad/s) everywhere, and its equations
        (29)-(32) follow from c = 1.585; so the stiffness is the input and EI is derived.
    length : float
        Beam length L [m].
    motor_inertia : float
        Motor inertia J [kg m^2].
    viscous_friction : float
        Viscous friction nu [N m s].
    motor_constant : float
        Electromechanical constant k of motor and servo-amplifier [N m / V].
    gear_ratio : float
        Reduction ratio n [-]; the motor-shaft angle is n * theta_m.
    voltage_limit : float
        Servo-amplifier input range u_max [V].
    beam_mass : float
        Mass of the uniform beam rho A L [kg] (SPEC 8). 0: the paper's massless beam.
    modes : int
        Flexible modes of the true plant, 1..4 (more than one needs a beam with mass).
    damping_ratio : float
        Modal structural damping zeta of every flexible mode [-].
    """

    tip_mass: float = spec(0.03, unit="kg", doc="true tip mass m", ge=1e-4, le=100)
    coulomb_friction: float = spec(0.02, unit="N m", doc="Coulomb friction on the motor shaft", ge=0, le=10)
    stiffness: float = spec(1.585, unit="N m", doc="beam stiffness c = 3EI/L", ge=1e-3, le=1e4)
    length: float = spec(0.5, unit="m", doc="beam length L", ge=0.01, le=10)
    motor_inertia: float = spec(6.87e-5, unit="kg m^2", doc="motor inertia J", ge=1e-8, le=10)
    viscous_friction: float = spec(1.041e-3, unit="N m s", doc="viscous friction nu", ge=0, le=10)
    motor_constant: float = spec(0.21, unit="N m/V", doc="motor constant k", ge=1e-4, le=100)
    gear_ratio: float = spec(50.0, unit="-", doc="gear reduction ratio n", ge=1, le=1000)
    voltage_limit: float = spec(10.0, unit="V", doc="voltage limit u_max", ge=1e-3, le=1000)
    beam_mass: float = spec(0.0, unit="kg", doc="beam mass rho A L (0: massless, one mode)", ge=0,
                            le=100)
    modes: int = spec(1, unit="-", doc="flexible modes of the true plant", ge=1, le=4)
    damping_ratio: float = spec(0.0, unit="-", doc="modal structural damping ratio", ge=0, le=0.5)

    def __post_init__(self) -> None:
        if self.modes > 1 and self.beam_mass <= 0.0:
            raise ScenarioError(
                "plant.modes", f"a massless beam with a point mass has one mode, got {self.modes} "
                "(give plant.beam_mass > 0 for higher modes)")

    @property
    def paper_beam(self) -> bool:
        """The paper's massless, undamped one-mode beam (the original one-mode kernel runs it;
        anything else runs the modal plant of SPEC 8)."""
        return self.beam_mass == 0.0 and self.damping_ratio == 0.0

    @property
    def flexural_rigidity(self) -> float:
        """EI = c L / 3 [N m^2], for information."""
        return self.stiffness * self.length / 3.0

    @property
    def omega0(self) -> float:
        """Natural frequency of the clamped beam, sqrt(c / (m L^2)) [rad/s]."""
        return math.sqrt(self.stiffness / (self.tip_mass * self.length**2))

    @property
    def A(self) -> float:
        """Motor gain k / (n J) [rad / (V s^2)] of G_m(s) = A / (s (s + B))."""
        return self.motor_constant / (self.gear_ratio * self.motor_inertia)

    @property
    def B(self) -> float:
        """Motor pole nu / J [1/s]."""
        return self.viscous_friction / self.motor_inertia


@dataclass(frozen=True)
class ControllerParams:
    """Two-stage GPI controller (paper section 3).

    Parameters
    ----------
    outer_pole : float
        a: the outer (tip) loop's triple closed-loop pole sits at -a [rad/s].
    inner_pole : float
        p: the inner (motor) loop's quadruple closed-loop pole sits at -p [rad/s].
    design_tip_mass : float
        Tip mass the controller is designed for [kg]; the true one may differ.
    discretization : str
        ``control.c2d`` method for both loops: tustin (default), zoh, foh, backward_diff, euler.
    anti_windup : bool
        Condition the inner controller on the voltage actually applied (its difference
        equation is fed the clipped output), so its integrator cannot wind up while the
        voltage saturates (off by default: the paper's law).
    computation_delay : int
        Samples between reading the sensors and applying the voltage computed from them
        [samples]: 0 (u_k applied over [t_k, t_k+1), the paper's timing) or 1 (over
        [t_k+1, t_k+2), 0 V before the first; a controller that needs the period to compute).
    adaptive : AdaptiveParams
        Online identification of omega_0 and retuning (SPEC 9; off by default).
    """

    outer_pole: float = spec(12.0, unit="rad/s", doc="outer loop triple pole a", ge=0.01, le=2000)
    inner_pole: float = spec(110.0, unit="rad/s", doc="inner loop quadruple pole p", ge=0.01, le=5000)
    design_tip_mass: float = spec(0.03, unit="kg", doc="tip mass assumed by the design", ge=1e-4,
                                  le=100)
    discretization: str = spec("tustin", doc="c2d method", choices=DISCRETIZATIONS)
    anti_windup: bool = spec(False, doc="condition the inner controller on the clipped voltage")
    computation_delay: int = spec(0, unit="samples", doc="samples from measuring to applying u",
                                  ge=0, le=1)
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)

    def design_w2(self, plant: PlantParams) -> float:
        """omega_0^2 assumed by the design, c / (m_design L^2) [rad^2/s^2]."""
        return plant.stiffness / (self.design_tip_mass * plant.length**2)


@dataclass(frozen=True)
class SensorParams:
    """What the controller sees.

    Parameters
    ----------
    encoder_resolution : float
        The hub angle is rounded to a multiple of this [rad] (0: perfect).
    torque_noise : float
        Standard deviation of the Gaussian noise on the strain-gauge torque [N m] (0: none).
    seed : int
        Seed of the noise generator; the same seed gives the same run.
    """

    encoder_resolution: float = spec(7e-5, unit="rad", doc="encoder quantisation step", ge=0, le=0.5)
    torque_noise: float = spec(0.0, unit="N m", doc="strain-gauge noise std", ge=0, le=10)
    seed: int = spec(0, doc="noise seed", ge=0, le=2**32 - 1)
