"""GPI controller design by coefficient matching (paper section 3, equations (18)-(28)).

Gains and discrete controllers are closed forms (`discretize`, computed by the kernel's
`design_into`), so a design costs microseconds; the python-control transfer functions
analysis needs are built lazily, on first access, and never on the simulation path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from . import kernel as _kernel
from .discretize import METHOD_CODES
from .params import ControllerParams, PlantParams

K: Any = _kernel  # numba dispatchers, untyped for mypy

__all__ = ["GPIDesign", "design_gpi", "inner_gains", "outer_gains"]


def _control() -> Any:
    import control  # analysis only: the hot path never imports it per design

    return control


@dataclass(frozen=True, eq=False)
class GPIDesign:
    """Gains, transfer functions and discrete controllers of the two-stage GPI design.

    Parameters
    ----------
    a, p : float
        Outer (triple) and inner (quadruple) closed-loop poles at -a, -p [rad/s].
    w2 : float
        omega_0^2 assumed by the design, c / (m_design L^2) [rad^2/s^2].
    A : float
        Motor gain k / (n J) [rad / (V s^2)].
    B : float
        Motor pole nu / J [1/s].
    sample_time : float
        Ts [s].
    method : str
        Discretisation, one of DISCRETIZATIONS (``control.c2d``'s meaning).
    vector : ndarray
        The compiled loop's design vector (slots ``kernel.D_*``), from which the gains and
        coefficients come: the simulator runs exactly these numbers.

    Notes
    -----
    ``gamma`` = (gamma_2 [1/s], gamma_1 [-], gamma_0 [1/s]) of the outer loop (poles at -a,
    x3) and ``alpha`` = (alpha_3 [1/s], alpha_2 [V/rad], alpha_1 [V/(rad s)], alpha_0
    [V/(rad s^2)]) of the inner loop (poles at -p, x4) are read from ``vector``.

    The python-control objects are properties built on first use (analysis only):
    ``outer``, ``inner`` (continuous controllers), ``theta_m_ff`` = s^2/w2 + 1,
    ``uc_ff`` = (s^2 + B s)/A (improper feedforwards), ``outer_d``, ``inner_d`` (the
    discrete controllers, from the closed-form coefficients the simulator uses, equal to
    ``control.c2d`` to rounding), ``bar`` = w2/(s^2 + w2) and ``motor`` = A/(s (s + B)).
    """

    a: float
    p: float
    w2: float
    A: float
    B: float
    sample_time: float
    method: str
    vector: np.ndarray = field(repr=False)  # the kernel's design vector (D_* slots)

    @cached_property
    def gamma(self) -> tuple[float, float, float]:
        """(gamma_2, gamma_1, gamma_0) of the outer loop."""
        d = self.vector
        return float(d[K.D_GAMMA2]), float(d[K.D_GAMMA1]), float(d[K.D_GAMMA0])

    @cached_property
    def alpha(self) -> tuple[float, float, float, float]:
        """(alpha_3, alpha_2, alpha_1, alpha_0) of the inner loop."""
        d = self.vector
        return (float(d[K.D_ALPHA3]), float(d[K.D_ALPHA2]), float(d[K.D_ALPHA1]),
                float(d[K.D_ALPHA0]))

    @property
    def omega0(self) -> float:
        """Design natural frequency sqrt(w2) [rad/s]."""
        return float(np.sqrt(self.w2))

    def discrete_coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(b_outer[2], a_outer[2], b_inner[3], a_inner[3]), highest power of z first,
        normalised to a[0] = 1."""
        return self._discrete

    @cached_property
    def _discrete(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        d = self.vector
        return (d[K.D_BO0:K.D_BO1 + 1].copy(), np.array([1.0, d[K.D_AO1]]),
                d[K.D_BI0:K.D_BI2 + 1].copy(), np.array([1.0, d[K.D_AI1], d[K.D_AI2]]))

    @cached_property
    def outer(self) -> Any:
        """(theta_m - theta_m*) / (theta_t* - theta_t) = (gamma_1 s + gamma_0) / (s + gamma_2)."""
        g2, g1, g0 = self.gamma
        return _control().tf([g1, g0], [1.0, g2])

    @cached_property
    def inner(self) -> Any:
        """(u_c - u_c*) / (theta_mr* - theta_m) = (alpha_2 s^2 + alpha_1 s + alpha_0) /
        (s (s + alpha_3))."""
        a3, a2, a1, a0 = self.alpha
        return _control().tf([a2, a1, a0], [1.0, a3, 0.0])

    @cached_property
    def theta_m_ff(self) -> Any:
        """theta_m* / theta_t* = s^2 / w2 + 1 (improper)."""
        return _control().tf([1.0 / self.w2, 0.0, 1.0], [1.0])

    @cached_property
    def uc_ff(self) -> Any:
        """u_c* / theta_m* = (s^2 + B s) / A (improper)."""
        return _control().tf([1.0 / self.A, self.B / self.A, 0.0], [1.0])

    @cached_property
    def outer_d(self) -> Any:
        """The discrete outer controller the simulator runs."""
        bo, ao, _, _ = self._discrete
        return _control().tf(bo, ao, self.sample_time)

    @cached_property
    def inner_d(self) -> Any:
        """The discrete inner controller the simulator runs."""
        _, _, bi, ai = self._discrete
        return _control().tf(bi, ai, self.sample_time)

    @cached_property
    def bar(self) -> Any:
        """Design beam model G_b(s) = w2 / (s^2 + w2)."""
        return _control().tf([self.w2], [1.0, 0.0, self.w2])

    @cached_property
    def motor(self) -> Any:
        """Motor model G_m(s) = A / (s (s + B))."""
        return _control().tf([self.A], [1.0, self.B, 0.0])


def outer_gains(a: float, w2: float) -> tuple[float, float, float]:
    """(gamma_2, gamma_1, gamma_0) matching (s + a)^3 with equation (22)."""
    return 3.0 * a, 3.0 * a**2 / w2 - 1.0, a**3 / w2 - 3.0 * a


def inner_gains(p: float, A: float, B: float) -> tuple[float, float, float, float]:
    """(alpha_3, alpha_2, alpha_1, alpha_0) matching (s + p)^4 with equation (28)."""
    alpha3 = 4.0 * p - B
    return alpha3, (6.0 * p**2 - alpha3 * B) / A, 4.0 * p**3 / A, p**4 / A


_DEFAULT_PLANT = PlantParams()
_DEFAULT_CONTROLLER = ControllerParams()


def design_gpi(
    plant: PlantParams | None = None,
    controller: ControllerParams | None = None,
    sample_time: float = 0.002,
) -> GPIDesign:
    """Design both GPI loops for the assumed tip mass (cached: designs are immutable).

    The motor and beam stiffness come from `plant` (the controller knows them); the tip mass
    from ``controller.design_tip_mass`` (it does not know the true one).
    """
    pl = plant or _DEFAULT_PLANT
    co = controller or _DEFAULT_CONTROLLER
    # keyed on the numbers the design depends on: a sweep of the true tip mass reuses one design
    # co.design_w2(pl), pl.A and pl.B written out (the same expressions, so the same numbers;
    # tests/core/test_design.py): three calls cost ~8 % of a design
    return _design(co.outer_pole, co.inner_pole,
                   pl.stiffness / (co.design_tip_mass * pl.length**2),
                   pl.motor_constant / (pl.gear_ratio * pl.motor_inertia),
                   pl.viscous_friction / pl.motor_inertia, float(sample_time), co.discretization)


def _compiled_entry(dispatcher: Any) -> Any:
    """The compiled function behind a numba dispatcher with one signature, called without the
    dispatcher's per-call type resolution (~0.6 us of a ~3 us design); the dispatcher itself
    when it has no single compiled signature yet."""
    sigs = dispatcher.signatures
    return dispatcher.overloads[sigs[0]].entry_point if len(sigs) == 1 else dispatcher


_N_DESIGN = int(K.N_DESIGN)
_design_into: Any = None


@lru_cache(maxsize=4096)
def _design(a: float, p: float, w2: float, A: float, B: float, Ts: float, method: str) -> GPIDesign:
    # the kernel's closed form (one compiled call), so analysis and simulation share numbers
    global _design_into
    d = np.empty(_N_DESIGN)
    if _design_into is None:
        K.design_into(a, p, w2, A, B, Ts, METHOD_CODES[method], d)  # compiles / loads the cache
        _design_into = _compiled_entry(K.design_into)
    else:
        _design_into(a, p, w2, A, B, Ts, METHOD_CODES[method], d)  # unboxes ints as floats too
    # a frozen dataclass's __init__ sets each field through object.__setattr__ (~2 us here,
    # where sweeps of designs spend their time); the instance is the same
    g = object.__new__(GPIDesign)
    g.__dict__.update(a=a, p=p, w2=w2, A=A, B=B, sample_time=Ts, method=method, vector=d)
    return g
