"""Frequency responses and stability margins of open loops, continuous or sampled.

Everything here is numpy on closed forms (no python-control): a loop is a vectorised function
omega [rad/s] -> L(j omega) or L(exp(j omega Ts)); crossings are found on a dense log grid and
refined by root finding. Conventions: L is the open loop of a negative-feedback loop (the
closed loop is stable when 1 + L has no zeros outside the stability region); phases follow the
-180 deg convention, unwrapped so that the low-frequency phase lies in (-360, 0] deg.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = [
    "Bode",
    "LoopMargins",
    "Nyquist",
    "RationalLoop",
    "bode_from",
    "loop_margins",
    "normalise_phase",
]

Response = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class Bode:
    """Bode data of one open loop.

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s].
    magnitude_db : ndarray
        20 log10 |L| [dB]; NaN where L has a pole on the axis (infinite gain).
    phase_deg : ndarray
        Unwrapped phase [deg], -180 deg convention: the first (lowest-frequency) value lies
        in (-360, 0].
    """

    omega: np.ndarray
    magnitude_db: np.ndarray
    phase_deg: np.ndarray


@dataclass(frozen=True, eq=False)
class Nyquist:
    """The Nyquist curve L(j omega), omega from low to the top of the grid (the mirror image
    for negative frequencies is its complex conjugate).

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s].
    real, imag : ndarray
        Re L and Im L [-].
    """

    omega: np.ndarray
    real: np.ndarray
    imag: np.ndarray


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of one open loop L (negative feedback).

    Parameters
    ----------
    phase_margin_deg : float or None
        Smallest phase margin over the gain crossovers, 180 + arg L wrapped to (-180, 180]
        [deg] (None: |L| never crosses 1).
    crossover_rad_s : float or None
        The gain crossover of that phase margin [rad/s].
    gain_margin_upper : float or None
        Factor by which the loop gain can grow before the closed loop loses stability [-]
        (None: it can grow without bound, or the loop is unstable).
    gain_margin_lower : float or None
        Factor (< 1) to which it can shrink before the closed loop loses stability: a
        conditionally stable loop has one [-] (None: none, or the loop is unstable).
    delay_margin_s : float or None
        Smallest extra loop delay that destabilises the loop: min over the gain crossovers
        of (phase lag to -1) / crossover [s] (None: no crossover, or the loop is unstable).
    min_return_difference : float
        min |1 + L| over the frequency grid: the distance of the Nyquist curve to -1 [-].
    stable : bool
        The closed loop at the nominal gain is stable.
    gain_crossovers : tuple of float
        Every frequency where |L| = 1 [rad/s].
    phase_crossovers : tuple of float
        Every frequency where L is real and negative (the critical gains sit there) [rad/s].
    """

    phase_margin_deg: float | None
    crossover_rad_s: float | None
    gain_margin_upper: float | None
    gain_margin_lower: float | None
    delay_margin_s: float | None
    min_return_difference: float
    stable: bool
    gain_crossovers: tuple[float, ...]
    phase_crossovers: tuple[float, ...]


def normalise_phase(phase_deg: np.ndarray) -> np.ndarray:
    """Shift an unwrapped phase curve by a multiple of 360 deg so that its first finite value
    lies in (-360, 0] (the -180 deg convention)."""
    finite = np.flatnonzero(np.isfinite(phase_deg))
    if finite.size == 0:
        return phase_deg
    first = phase_deg[finite[0]]
    k = np.ceil(first / 360.0 - 1e-12)  # smallest shift that brings `first` to <= 0
    return phase_deg - 360.0 * k


class RationalLoop:
    """A continuous rational open loop gain * prod(s - z_i) / prod(s - p_i).

    Roots within a relative 1e-9 of the imaginary axis are put on it: the loop is then
    treated as indented to the right of them (a pole there is a limit of stable poles), so its
    phase falls by 180 deg across an undamped pole pair instead of jumping by +-180 at random.

    Parameters
    ----------
    num, den : sequence of float
        Polynomial coefficients in s, highest power first.
    """

    def __init__(self, num: np.ndarray | list[float], den: np.ndarray | list[float]) -> None:
        num = np.trim_zeros(np.asarray(num, dtype=float), "f")
        den = np.trim_zeros(np.asarray(den, dtype=float), "f")
        self.num, self.den = num, den
        self.gain = float(num[0] / den[0])
        self.zeros = _snap(np.roots(num))
        self.poles = _snap(np.roots(den))

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(omega, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.polyval(self.num, s) / np.polyval(self.den, s)

    def phase_deg(self, omega: np.ndarray) -> np.ndarray:
        """Continuous phase from the factors (each factor's angle unwrapped on its own), in
        the -180 deg convention."""
        s = 1j * np.asarray(omega, dtype=float)
        ph = np.full(s.shape, 0.0 if self.gain > 0 else np.pi)
        for z in self.zeros:
            ph += np.unwrap(np.angle(s - z))
        for p in self.poles:
            ph -= np.unwrap(np.angle(s - p))
        return normalise_phase(np.degrees(ph))

    def has_axis_pole_at_zero(self) -> bool:
        return bool(np.any(self.poles == 0))

    def closed_loop_stable(self) -> bool:
        """Closed loop 1 + L = 0: den + num, every root strictly in the left half-plane."""
        n = max(self.num.size, self.den.size)
        char = np.pad(self.den, (n - self.den.size, 0)) + np.pad(self.num, (n - self.num.size, 0))
        roots = np.roots(np.trim_zeros(char, "f"))
        scale = max(1.0, float(np.max(np.abs(roots)))) if roots.size else 1.0
        return bool(np.all(roots.real < -1e-9 * scale))


def _snap(roots: np.ndarray) -> np.ndarray:
    roots = np.asarray(roots, dtype=complex).copy()
    near = np.abs(roots.real) <= 1e-9 * np.maximum(np.abs(roots), 1.0)
    roots[near] = 1j * roots[near].imag
    return roots


def bode_from(omega: np.ndarray, values: np.ndarray, phase_deg: np.ndarray | None = None) -> Bode:
    """Bode data from L on a grid; the phase unwrapped from the values unless given."""
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.abs(values)
        mag_db = np.where(np.isfinite(mag) & (mag > 0), 20.0 * np.log10(mag), np.nan)
    if phase_deg is None:
        ok = np.isfinite(values)
        phase_deg = np.full(values.shape, np.nan)
        if ok.any():
            phase_deg[ok] = np.degrees(np.unwrap(np.angle(values[ok])))
        phase_deg = normalise_phase(phase_deg)
    return Bode(omega=np.asarray(omega, dtype=float), magnitude_db=mag_db,
                phase_deg=np.where(np.isfinite(mag_db), phase_deg, np.nan))


def _crossings(fun: Response, omega: np.ndarray, g: np.ndarray,
               valid: Callable[[complex], bool], h: Callable[[complex], float]) -> list[float]:
    """Roots of h(L(omega)) from the sign changes of g on the grid, refined by brentq and kept
    when `valid` holds at the root (a jump through an axis pole is not a crossing)."""
    out: list[float] = []
    ok = np.isfinite(g)
    s = np.sign(g)
    idx = np.flatnonzero(ok[:-1] & ok[1:] & (s[:-1] * s[1:] < 0))
    exact = np.flatnonzero(ok & (g == 0))
    for i in exact:
        if valid(complex(fun(omega[i : i + 1])[0])):
            out.append(float(omega[i]))
    for i in idx:
        lo, hi = float(omega[i]), float(omega[i + 1])
        try:
            w = brentq(lambda x: h(complex(fun(np.array([x]))[0])), lo, hi, xtol=1e-12 * hi,
                       rtol=1e-13, maxiter=200)
        except ValueError:
            continue
        if valid(complex(fun(np.array([w]))[0])):
            out.append(float(w))
    return sorted(out)


def loop_margins(fun: Response, omega: np.ndarray, stable: bool,
                 endpoints: tuple[float, ...] = ()) -> LoopMargins:
    """Margins of the open loop `fun` (omega [rad/s] -> complex L) on the grid `omega`.

    Parameters
    ----------
    fun : callable
        Vectorised frequency response of L.
    omega : ndarray
        Dense, increasing grid [rad/s] covering every crossing (log-spaced).
    stable : bool
        Whether the closed loop at the nominal gain is stable (from its poles).
    endpoints : tuple of float
        Frequencies where L is real by symmetry (0 when L(0) is finite, the Nyquist
        frequency of a sampled loop): they count as phase crossovers when L < 0 there.

    Returns
    -------
    LoopMargins
    """
    L = fun(omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        logmag = np.log(np.abs(L))
    wgc = _crossings(fun, omega, logmag,
                     lambda v: bool(np.isfinite(v) and abs(abs(v) - 1.0) < 1e-6),
                     lambda v: float(np.log(abs(v))))

    def neg_real(v: complex) -> bool:
        return bool(np.isfinite(v) and v.real < 0 and abs(v.imag) <= 1e-6 * abs(v))

    # phase crossovers: Im L changes sign where Re L < 0
    im = np.where(np.isfinite(L) & (L.real < 0), L.imag, np.nan)
    wpc = _crossings(fun, omega, im, neg_real, lambda v: float(v.imag))
    for w in endpoints:
        v = complex(fun(np.array([w]))[0])
        if neg_real(v):
            wpc.append(float(w))
    wpc = sorted(set(wpc))
    pms = []
    lags = []
    for w in wgc:
        v = complex(fun(np.array([w]))[0])
        ang = float(np.degrees(np.angle(v)))  # (-180, 180]
        pm = (ang + 180.0 + 180.0) % 360.0 - 180.0  # 180 + arg L, wrapped to [-180, 180)
        if pm == -180.0:
            pm = 180.0
        pms.append(pm)
        lags.append(np.radians(pm % 360.0) / w)  # extra lag that brings this point to -1
    pm_min: float | None = None
    w_pm: float | None = None
    if pms:
        i = int(np.argmin(pms))
        pm_min, w_pm = float(pms[i]), float(wgc[i])
    crit = [1.0 / abs(complex(fun(np.array([w]))[0])) for w in wpc]
    upper = min((k for k in crit if k > 1.0), default=None)
    lower = max((k for k in crit if k < 1.0), default=None)
    delay = float(min(lags)) if lags else None
    if not stable:  # margins of a loop that is already unstable do not exist
        upper = lower = delay = None
    rd = np.abs(1.0 + L)
    rd = np.where(np.isfinite(rd), rd, np.inf)
    j = int(np.argmin(rd))
    rmin = float(rd[j])
    if 0 < j < omega.size - 1 and np.isfinite(rmin):
        res = minimize_scalar(lambda x: abs(1.0 + complex(fun(np.array([x]))[0])),
                              bounds=(float(omega[j - 1]), float(omega[j + 1])), method="bounded",
                              options={"xatol": 1e-10 * float(omega[j])})
        rmin = min(rmin, float(res.fun))
    return LoopMargins(
        phase_margin_deg=pm_min, crossover_rad_s=w_pm,
        gain_margin_upper=None if upper is None else float(upper),
        gain_margin_lower=None if lower is None else float(lower),
        delay_margin_s=delay, min_return_difference=rmin, stable=bool(stable),
        gain_crossovers=tuple(wgc), phase_crossovers=tuple(wpc),
    )
