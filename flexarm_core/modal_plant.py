"""The modal plant of `beam.py` packed for the compiled loop of `kernel_modal.py`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from . import kernel_modal as _km
from .beam import ModalBeam, modal_beam
from .params import PlantParams

__all__ = ["ModalPlant", "modal_plant"]

KM: Any = _km  # numba dispatchers, untyped for mypy


@dataclass(frozen=True, eq=False)
class ModalPlant:
    """Continuous state space X' = A X + Bc [tau_hub_total, T_tip] of the hub + N modes, and the
    per-sample data of the compiled loop.

    Attributes
    ----------
    beam : ModalBeam
        The modal data it is built from.
    A : ndarray
        (nx, nx), X = [theta, q_1..q_N, theta', q_1'..q_N'].
    Bc : ndarray
        (nx, 2): generalised hub force [N m] and tip torque [N m] columns.
    Eh : ndarray
        (nx + 2, nx + 2) augmented exponential over one sample.
    Esub : ndarray
        The same over one sub-step hs = h / nsub.
    hs : float
        Sub-step [s], at most SUBSTEP_RAD / |lambda|_max (the hub-reversal grid).
    nsub : int
        Sub-steps per sample.
    wmax : float
        Largest |eigenvalue| of A [1/s].
    md : ndarray
        (N, 8) per-mode data of the stuck hub (see `kernel_modal.MD_*`).
    jimp : ndarray
        (nx,) state jump of a unit tip impulse [per N m s].
    ytht, ygam : ndarray
        (nx,) rows giving theta_t [rad] and Gamma [N m].
    """

    beam: ModalBeam
    A: np.ndarray
    Bc: np.ndarray
    Eh: np.ndarray
    Esub: np.ndarray
    hs: float
    nsub: int
    wmax: float
    md: np.ndarray
    jimp: np.ndarray
    ytht: np.ndarray
    ygam: np.ndarray

    @cached_property
    def flat(self) -> np.ndarray:
        """Everything as one float vector, the compiled loop's MP argument (unpacked by
        `kernel_modal.unpack`): [nx, nsub, hs, wmax, A, Bc, Esub, Eh, md, jimp, ytht, ygam]."""
        nx = self.A.shape[0]
        return np.concatenate([[nx, self.nsub, self.hs, self.wmax], self.A.ravel(),
                               self.Bc.ravel(), self.Esub.ravel(), self.Eh.ravel(),
                               self.md.ravel(), self.jimp, self.ytht, self.ygam])


@lru_cache(maxsize=256)
def modal_plant(plant: PlantParams, sample_time: float) -> ModalPlant:
    """Build (and cache: sweeps reuse it) the compiled loop's data for a plant and a Ts."""
    b = modal_beam(plant)
    nq = b.n_modes + 1
    nx = 2 * nq
    Mm = b.mass_matrix()
    K = b.stiffness_matrix()
    D = b.damping_matrix(plant.viscous_friction * plant.gear_ratio**2)
    Mi = np.linalg.inv(Mm)
    A = np.zeros((nx, nx))
    A[:nq, nq:] = np.eye(nq)
    A[nq:, :nq] = -Mi @ K
    A[nq:, nq:] = -Mi @ D
    Bc = np.zeros((nx, 2))
    Bc[nq:, 0] = Mi[:, 0]
    Bc[nq:, 1] = Mi @ b.tip_force_vector()
    wmax = float(np.max(np.abs(np.linalg.eigvals(A))))
    h = sample_time
    nsub = int(min(_km.MAX_SUBSTEPS, max(1, math.ceil(wmax * h / _km.SUBSTEP_RAD - 1e-9))))
    hs = h / nsub
    Eh = KM.expm_aug(A, Bc, h)
    Esub = KM.expm_aug(A, Bc, hs)
    md = np.zeros((b.n_modes, _km.N_MD))
    z = b.damping_ratio
    md[:, _km.MD_W] = b.omega
    md[:, _km.MD_SIG] = z * b.omega
    md[:, _km.MD_WD] = b.omega * math.sqrt(1.0 - z * z)
    md[:, _km.MD_H] = b.coupling
    md[:, _km.MD_FTIP] = b.phi_tip / (b.length * b.modal_mass)
    md[:, _km.MD_DEC] = np.exp(-md[:, _km.MD_SIG] * h)
    md[:, _km.MD_COS] = np.cos(md[:, _km.MD_WD] * h)
    md[:, _km.MD_SIN] = np.sin(md[:, _km.MD_WD] * h)
    jimp = np.zeros(nx)
    jimp[nq:] = Mi @ b.tip_force_vector()
    ytht = np.zeros(nx)
    ytht[:nq] = b.tip_angle_row()
    ygam = np.zeros(nx)
    ygam[:nq] = b.gamma_row()
    return ModalPlant(b, A, Bc, Eh, Esub, hs, nsub, wmax, md, jimp, ytht, ygam)
