"""GPI controller design by coefficient matching (paper section 3, equations (18)-(28))."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import control
import numpy as np

from .params import ControllerParams, PlantParams


@dataclass(frozen=True, eq=False)
class GPIDesign:
    """Gains, transfer functions and discrete controllers of the two-stage GPI design.

    Parameters
    ----------
    w2 : float
        omega_0^2 assumed by the design, c / (m_design L^2) [rad^2/s^2].
    A : float
        Motor gain k / (n J) [rad / (V s^2)].
    B : float
        Motor pole nu / J [1/s].
    gamma : tuple of float
        (gamma_2 [1/s], gamma_1 [-], gamma_0 [1/s]) of the outer loop, poles at -a (x3).
    alpha : tuple of float
        (alpha_3 [1/s], alpha_2 [V/rad], alpha_1 [V/(rad s)], alpha_0 [V/(rad s^2)]) of the
        inner loop, poles at -p (x4).
    outer, inner : control.TransferFunction
        (theta_m - theta_m*) / (theta_t* - theta_t) = (gamma_1 s + gamma_0) / (s + gamma_2),
        (u_c - u_c*) / (theta_mr* - theta_m) = (alpha_2 s^2 + alpha_1 s + alpha_0) / (s (s + alpha_3)).
    theta_m_ff, uc_ff : control.TransferFunction
        The (improper) feedforwards theta_m* / theta_t* = s^2 / w2 + 1 and
        u_c* / theta_m* = (s^2 + B s) / A.
    outer_d, inner_d : control.TransferFunction
        Both loops discretised at `sample_time` with `method` through ``control.c2d``.
    bar, motor : control.TransferFunction
        Design models G_b(s) = w2 / (s^2 + w2) and G_m(s) = A / (s (s + B)).
    """

    a: float
    p: float
    w2: float
    A: float
    B: float
    gamma: tuple[float, float, float]
    alpha: tuple[float, float, float, float]
    outer: control.TransferFunction
    inner: control.TransferFunction
    theta_m_ff: control.TransferFunction
    uc_ff: control.TransferFunction
    outer_d: control.TransferFunction
    inner_d: control.TransferFunction
    bar: control.TransferFunction
    motor: control.TransferFunction
    sample_time: float
    method: str

    @property
    def omega0(self) -> float:
        """Design natural frequency sqrt(w2) [rad/s]."""
        return float(np.sqrt(self.w2))

    def discrete_coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(b_outer[2], a_outer[2], b_inner[3], a_inner[3]), normalised to a[0] = 1."""
        return self._discrete

    @cached_property
    def _discrete(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return _coefficients(self.outer_d, 2) + _coefficients(self.inner_d, 3)


def _coefficients(tf: control.TransferFunction, n: int) -> tuple[np.ndarray, np.ndarray]:
    num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
    b = np.zeros(n)
    a = np.zeros(n)
    b[n - num.size :] = num  # align on the highest power of z
    a[n - den.size :] = den
    return b / a[0], a / a[0]


def outer_gains(a: float, w2: float) -> tuple[float, float, float]:
    """(gamma_2, gamma_1, gamma_0) matching (s + a)^3 with equation (22)."""
    return 3.0 * a, 3.0 * a**2 / w2 - 1.0, a**3 / w2 - 3.0 * a


def inner_gains(p: float, A: float, B: float) -> tuple[float, float, float, float]:
    """(alpha_3, alpha_2, alpha_1, alpha_0) matching (s + p)^4 with equation (28)."""
    alpha3 = 4.0 * p - B
    return alpha3, (6.0 * p**2 - alpha3 * B) / A, 4.0 * p**3 / A, p**4 / A


def design_gpi(
    plant: PlantParams | None = None,
    controller: ControllerParams | None = None,
    sample_time: float = 0.002,
) -> GPIDesign:
    """Design both GPI loops for the assumed tip mass (cached: designs are immutable).

    The motor and beam stiffness come from `plant` (the controller knows them); the tip mass
    from ``controller.design_tip_mass`` (it does not know the true one).
    """
    plant = plant or PlantParams()
    controller = controller or ControllerParams()
    # keyed on the numbers the design depends on: a sweep of the true tip mass reuses one design
    return _design(controller.outer_pole, controller.inner_pole, controller.design_w2(plant),
                   plant.A, plant.B, float(sample_time), controller.discretization)


@lru_cache(maxsize=4096)
def _design(a: float, p: float, w2: float, A: float, B: float, Ts: float, method: str) -> GPIDesign:
    g2, g1, g0 = outer_gains(a, w2)
    a3, a2, a1, a0 = inner_gains(p, A, B)
    outer = control.tf([g1, g0], [1.0, g2])
    inner = control.tf([a2, a1, a0], [1.0, a3, 0.0])
    return GPIDesign(
        a=a, p=p, w2=w2, A=A, B=B,
        gamma=(g2, g1, g0), alpha=(a3, a2, a1, a0),
        outer=outer, inner=inner,
        theta_m_ff=control.tf([1.0 / w2, 0.0, 1.0], [1.0]),
        uc_ff=control.tf([1.0 / A, B / A, 0.0], [1.0]),
        outer_d=control.c2d(outer, Ts, method=method),
        inner_d=control.c2d(inner, Ts, method=method),
        bar=control.tf([w2], [1.0, 0.0, w2]),
        motor=control.tf([A], [1.0, B, 0.0]),
        sample_time=Ts, method=method,
    )
