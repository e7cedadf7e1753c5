"""The Euler–Bernoulli beam with a tip mass, clamped to a hub that turns on its motor (SPEC 8).

Model (small deflections in the frame rotating with the hub). theta is the hub angle at the gear
output, w(x, t) the beam's deflection from the hub's radial line (positive in the +theta
direction), 0 <= x <= L. A point of the beam sits at x theta + w(x, t); the tip mass M (no rotary
inertia) at L theta + w(L, t). Uniform beam: EI = c L / 3 (the stiffness c stays the input),
rho A = beam_mass / L. Energies:

    T = 1/2 J n^2 theta'^2 + 1/2 int_0^L rho A (x theta' + w_t)^2 dx + 1/2 M (L theta' + w_t(L))^2
    V = 1/2 int_0^L EI w_xx^2 dx

Assumed modes w = sum_i phi_i(x) q_i(t), with phi_i the exact eigenfunctions of the beam clamped
to a locked hub with the tip mass (orthogonal in both energies):

    phi(x) = cosh bx - cos bx - s (sinh bx - sin bx),  s = (cosh bL + cos bL) / (sinh bL + sin bL)

and bL = x_i the roots of 1 + cos x cosh x + mu x (cos x sinh x - sin x cosh x) = 0,
mu = M / (rho A L), omega_i = x_i^2 / L^2 sqrt(EI / (rho A)). Lagrange's equations, with
m_i = int rho A phi_i^2 + M phi_i(L)^2, k_i = int EI phi_i''^2 = omega_i^2 m_i,
h_i = int rho A x phi_i + M L phi_i(L) (the hub coupling) and I_b = rho A L^3 / 3:

    (J n^2 + I_b + M L^2) theta'' + sum_i h_i q_i'' + nu n^2 theta'
        = k n u - n Gc f + tau_hub + T_tip                                      (hub, gear output)
    h_i theta'' + m_i q_i'' + 2 zeta omega_i m_i q_i' + k_i q_i = (phi_i(L) / L) T_tip    (mode i)

f is the Coulomb friction direction on the motor shaft (stick-slip, as in the one-mode kernel),
tau_hub a load torque on the gear output shaft, T_tip a torque about the hub axis applied at the
tip (a force T_tip / L normal to the beam: its virtual work is T_tip d(theta + w(L)/L)), zeta
the modal structural damping (it acts on the deflection, not on the rigid rotation).

Outputs: the gauges' root bending moment Gamma = -EI w''(0, t) (sign chosen so that the massless
one-mode limit gives the paper's Gamma = c (theta_m - theta_t)); the tip angle seen from the hub
theta_t = theta + w(L) / L. For an eigenfunction, EI phi_i''(0) = omega_i^2 h_i (moment balance).

The massless beam (beam_mass = 0) has one mode, the static cantilever shape
phi = x^2 (3L - x) / (2 L^3): m = M, h = M L, k = 3 EI / L^3 = c / L^2, which is exactly the
paper's model (4)-(6).

Validity: small deflections (|w(L)| / L well under 0.1 rad, SPEC 7's model_valid), a slender beam
(Euler–Bernoulli: no shear or rotary inertia of the section, good while the modes' half
wavelengths L / x_i stay far above the diameter) and a point tip mass (its rotary inertia about
its own centre neglected, good while its radius is small against L).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .params import PlantParams

__all__ = [
    "MAX_MODES",
    "ModalBeam",
    "clamped_frequencies",
    "clamped_roots",
    "free_frequencies",
    "frequency_equation",
    "modal_beam",
]

MAX_MODES = 4
_GAUSS_POINTS = 96  # Gauss-Legendre on [0, L]: exact to rounding for x_i <= 15


def frequency_equation(x: float, mu: float) -> float:
    """1 + cos x cosh x + mu x (cos x sinh x - sin x cosh x), divided by cosh x (same roots,
    no overflow)."""
    return (1.0 / math.cosh(x) + math.cos(x)
            + mu * x * (math.cos(x) * math.tanh(x) - math.sin(x)))


@lru_cache(maxsize=4096)
def clamped_roots(mu: float, n: int) -> tuple[float, ...]:
    """The first n roots x_i = beta_i L of the clamped-tip-mass frequency equation.

    Parameters
    ----------
    mu : float
        Tip mass over beam mass, M / (rho A L) [-], >= 0.
    n : int
        How many roots.

    Returns
    -------
    tuple of float
        Root i lies in ((i - 1) pi, i pi): the scaled equation alternates in sign at k pi.
    """
    roots = []
    for i in range(1, n + 1):
        lo, hi = (i - 1) * math.pi, i * math.pi
        flo = frequency_equation(lo, mu) if i > 1 else 2.0
        for _ in range(200):  # bisection to the last bit: robust for any mu
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            fm = frequency_equation(mid, mu)
            if (fm > 0) == (flo > 0):
                lo, flo = mid, fm
            else:
                hi = mid
        roots.append(0.5 * (lo + hi))
    return tuple(roots)


@dataclass(frozen=True, eq=False)
class ModalBeam:
    """Modal data of the beam with tip mass on its hub, N clamped modes (see the module text).

    Attributes
    ----------
    length : float
        L [m].
    flexural_rigidity : float
        EI [N m^2].
    hub_inertia : float
        J n^2 [kg m^2], the motor at the gear output.
    rigid_inertia : float
        J n^2 + I_b + M L^2 [kg m^2], everything turning rigidly with the hub.
    roots : ndarray
        x_i = beta_i L [-] (empty for the massless beam).
    omega : ndarray
        Clamped natural frequencies omega_i [rad/s].
    modal_mass, modal_stiffness, coupling : ndarray
        m_i [kg], k_i [N/m], h_i [kg m] (generalised coordinates q_i [m]).
    phi_tip : ndarray
        phi_i(L) [-].
    phi2_root : ndarray
        phi_i''(0) [1/m^2].
    damping_ratio : float
        zeta [-].
    massless : bool
        The paper's massless one-mode beam.
    """

    length: float
    flexural_rigidity: float
    hub_inertia: float
    rigid_inertia: float
    roots: np.ndarray
    omega: np.ndarray
    modal_mass: np.ndarray
    modal_stiffness: np.ndarray
    coupling: np.ndarray
    phi_tip: np.ndarray
    phi2_root: np.ndarray
    damping_ratio: float
    massless: bool

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    def shapes(self, x: np.ndarray) -> np.ndarray:
        """phi_i(x) [-], shape (N, len(x)), x in [0, L] [m]."""
        x = np.asarray(x, dtype=float)
        if self.massless:
            L = self.length
            return (x**2 * (3 * L - x) / (2 * L**3))[None, :]
        return np.stack([_phi(r, x / self.length)[0] * s
                         for r, s in zip(self.roots, self._scale, strict=True)])

    @property
    def _scale(self) -> np.ndarray:
        # phi_tip = raw phi(L) * scale: recover the normalisation of each shape
        raw = np.array([_phi(r, np.array([1.0]))[0][0] for r in self.roots])
        return self.phi_tip / raw

    def mass_matrix(self) -> np.ndarray:
        """(N+1, N+1) mass matrix over z = [theta, q_1..q_N]."""
        n = self.n_modes
        Mm = np.zeros((n + 1, n + 1))
        Mm[0, 0] = self.rigid_inertia
        Mm[0, 1:] = Mm[1:, 0] = self.coupling
        Mm[1:, 1:] = np.diag(self.modal_mass)
        return Mm

    def stiffness_matrix(self) -> np.ndarray:
        """(N+1, N+1) stiffness matrix (the rigid rotation costs nothing)."""
        K = np.zeros((self.n_modes + 1,) * 2)
        K[1:, 1:] = np.diag(self.modal_stiffness)
        return K

    def damping_matrix(self, hub_viscous: float) -> np.ndarray:
        """(N+1, N+1): nu n^2 on the hub, 2 zeta omega_i m_i on the modes."""
        D = np.zeros((self.n_modes + 1,) * 2)
        D[0, 0] = hub_viscous
        D[1:, 1:] = np.diag(2 * self.damping_ratio * self.omega * self.modal_mass)
        return D

    def tip_force_vector(self) -> np.ndarray:
        """Generalised force of a unit torque about the hub axis at the tip: [1, phi_i(L)/L]."""
        return np.concatenate([[1.0], self.phi_tip / self.length])

    def gamma_row(self) -> np.ndarray:
        """Gamma = -EI sum phi_i''(0) q_i as a row over z [N m per m]."""
        return np.concatenate([[0.0], -self.flexural_rigidity * self.phi2_root])

    def tip_angle_row(self) -> np.ndarray:
        """theta_t = theta + sum phi_i(L) q_i / L as a row over z."""
        return np.concatenate([[1.0], self.phi_tip / self.length])

    def free_frequencies(self) -> np.ndarray:
        """Natural frequencies with the hub free on its motor (no friction) [rad/s], one per
        mode: the flexible roots of det(K - omega^2 M) = 0 (the rigid rotation's 0 dropped)."""
        Mm, K = self.mass_matrix(), self.stiffness_matrix()
        Lc = np.linalg.cholesky(Mm)
        Li = np.linalg.inv(Lc)
        lam = np.linalg.eigvalsh(Li @ K @ Li.T)
        return np.sqrt(np.sort(np.maximum(lam, 0.0))[1:])


def _phi(root: float, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Raw clamped eigenfunction and its second derivative (times L^2 / root^2) at xi = x / L,
    written with decaying exponentials so that no cancellation of cosh against sinh remains."""
    z = root * xi
    s_num_m = -math.exp(-root) + math.sin(root) - math.cos(root)  # (sinh+sin) - (cosh+cos)
    den = math.sinh(root) + math.sin(root)
    one_minus_s = s_num_m / den  # 1 - s, accurate
    one_plus_s = 2.0 - one_minus_s
    s = 1.0 - one_minus_s
    # cosh z - s sinh z = ((1 - s) e^z + (1 + s) e^-z) / 2; cosh z + ... for the second derivative
    ch_m_sh = 0.5 * (one_minus_s * np.exp(z) + one_plus_s * np.exp(-z))
    phi = ch_m_sh - np.cos(z) + s * np.sin(z)
    d2 = ch_m_sh + np.cos(z) - s * np.sin(z)
    return phi, d2


@lru_cache(maxsize=1)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def _assemble(plant: PlantParams) -> ModalBeam:
    L, M = plant.length, plant.tip_mass
    EI = plant.flexural_rigidity
    Jh = plant.motor_inertia * plant.gear_ratio**2
    zeta = plant.damping_ratio
    if plant.beam_mass <= 0.0:
        c = plant.stiffness
        return ModalBeam(L, EI, Jh, Jh + M * L * L, np.empty(0), np.array([math.sqrt(c / (M * L * L))]),
                         np.array([M]), np.array([c / L**2]), np.array([M * L]), np.array([1.0]),
                         np.array([3.0 / L**2]), zeta, True)
    rhoA = plant.beam_mass / L
    mu = M / plant.beam_mass
    roots = np.array(clamped_roots(mu, plant.modes))
    xi, wq = _gauss(_GAUSS_POINTS)
    n = roots.size
    phi = np.empty((n, xi.size))
    d2 = np.empty((n, xi.size))
    tip = np.empty(n)
    root2 = np.empty(n)
    for i, r in enumerate(roots):
        p, q = _phi(float(r), xi)
        pt, _ = _phi(float(r), np.array([1.0]))
        _, q0 = _phi(float(r), np.array([0.0]))
        phi[i] = p
        d2[i] = q * (r / L) ** 2
        tip[i] = pt[0]
        root2[i] = q0[0] * (r / L) ** 2
    # mass and stiffness by quadrature; their off-diagonal terms vanish (orthogonality, checked)
    Mq = rhoA * L * (phi * wq) @ phi.T + M * np.outer(tip, tip)
    Kq = EI * L * (d2 * wq) @ d2.T
    scale = np.sqrt(np.diag(Mq))
    off = np.max(np.abs(Mq / np.outer(scale, scale) - np.eye(n)))
    if off > 1e-8:  # pragma: no cover - a broken eigenfunction, never for N <= 4
        raise ArithmeticError(f"clamped modes not orthogonal ({off:.1e})")
    # normalise every shape to the arm's whole flexible mass, so the q_i are commensurate
    norm = math.sqrt(rhoA * L + M) / scale
    m = np.full(n, rhoA * L + M)
    k = np.diag(Kq) * norm**2
    h = (rhoA * L * (phi * wq) @ (xi * L) + M * L * tip) * norm
    return ModalBeam(L, EI, Jh, Jh + rhoA * L**3 / 3 + M * L * L, roots, np.sqrt(k / m), m, k, h,
                     tip * norm, root2 * norm, zeta, False)


@lru_cache(maxsize=256)
def modal_beam(plant: PlantParams) -> ModalBeam:
    """The modal data of a plant's beam (cached: sweeps reuse it)."""
    return _assemble(plant)


def clamped_frequencies(plant: PlantParams) -> np.ndarray:
    """Natural frequencies with the hub locked [rad/s], one per mode of the plant."""
    return modal_beam(plant).omega.copy()


def free_frequencies(plant: PlantParams) -> np.ndarray:
    """Natural frequencies with the hub free on its motor, no friction [rad/s], one per mode."""
    return modal_beam(plant).free_frequencies()


def modal_beam_shape(plant: PlantParams, theta_m: float, q: np.ndarray,
                     n_points: int = 32) -> np.ndarray:
    """Points (n, 2) [m] of the bent beam in the horizontal plane from its modal coordinates
    (SPEC 6 with the modes of SPEC 8): the hub frame rotated by theta_m, the beam deflected by
    w(x) = sum_i phi_i(x) q_i (positive in the +theta direction, so the tip sits at angle
    theta_m + w(L)/L). For the paper's beam, q = [L (theta_t - theta_m)] gives the cubic of
    `analysis.beam_shape`.

    Parameters
    ----------
    plant : PlantParams
        The true arm (its modes).
    theta_m : float
        Hub angle [rad].
    q : ndarray
        Modal coordinates q_1..q_N [m] (`SimulationResult.modal[:, k]`).
    n_points : int
        Points along the beam.
    """
    b = modal_beam(plant)
    x = np.linspace(0.0, plant.length, n_points)
    w = np.asarray(q, dtype=float) @ b.shapes(x)
    c, s = math.cos(theta_m), math.sin(theta_m)
    return np.column_stack([c * x - s * w, s * x + c * w])
