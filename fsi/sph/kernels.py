"""Smoothing kernels W(r, h) with support 2h.

Cubic spline: seed Eq. 3 (Monaghan & Lattanzio 1985),
    alpha_D = 10 / (7 pi h^2) in 2D, 1 / (pi h^3) in 3D.
Wendland C2 (Wendland 1995): W = alpha_D (1 - q/2)^4 (2q + 1),
    alpha_D = 7 / (4 pi h^2) in 2D, 21 / (16 pi h^3) in 3D.

`gradient_factor` returns F with grad_a W_ab = F * (r_a - r_b), so a pair
loop never divides by r itself.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from fsi.config import KernelName

CUBIC_SPLINE = 0
WENDLAND_C2 = 1

KERNEL_IDS = {KernelName.CUBIC_SPLINE: CUBIC_SPLINE, KernelName.WENDLAND_C2: WENDLAND_C2}


def normalisation(kernel: KernelName, dim: int, h: float) -> float:
    """alpha_D [1/m^dim]."""
    kernel = KernelName(kernel)
    if kernel is KernelName.CUBIC_SPLINE:
        return 10.0 / (7.0 * math.pi * h ** 2) if dim == 2 else 1.0 / (math.pi * h ** 3)
    return 7.0 / (4.0 * math.pi * h ** 2) if dim == 2 else 21.0 / (16.0 * math.pi * h ** 3)


@njit(cache=True, inline="always")
def kernel_and_gradient(r, inverse_h, alpha_d, kernel_id):
    """(W, F) at distance r: the kernel and F = (dW/dr) / r, so that
    grad_a W_ab = F * r_ab (r_ab = r_a - r_b); both 0 beyond 2h. One
    evaluation, since the pair loop needs both and they share their powers."""
    q = r * inverse_h
    if q >= 2.0:
        return 0.0, 0.0
    scale = alpha_d * inverse_h * inverse_h
    if kernel_id == CUBIC_SPLINE:
        if q < 1.0:
            # d/dr of alpha (1 - 1.5 q^2 + 0.75 q^3) / r = alpha (-3 + 2.25 q) / h^2
            return alpha_d * (1.0 - 1.5 * q * q + 0.75 * q * q * q), scale * (-3.0 + 2.25 * q)
        t = 2.0 - q
        return alpha_d * 0.25 * t * t * t, -0.75 * scale * t * t / q
    t = 1.0 - 0.5 * q
    t3 = t * t * t
    # dW/dq = -5 q alpha (1 - q/2)^3, and q / r = 1 / h
    return alpha_d * t3 * t * (2.0 * q + 1.0), -5.0 * scale * t3


@njit(cache=True, inline="always")
def kernel_value(q, alpha_d, kernel_id):
    """W at q = r / h."""
    return kernel_and_gradient(q, 1.0, alpha_d, kernel_id)[0]


@njit(cache=True, inline="always")
def gradient_factor(r, h, alpha_d, kernel_id):
    """(dW/dr) / r, so that grad_a W_ab = factor * r_ab (r_ab = r_a - r_b)."""
    return kernel_and_gradient(r, 1.0 / h, alpha_d, kernel_id)[1]


def kernel_values(r: np.ndarray, h: float, kernel: KernelName, dim: int) -> np.ndarray:
    """W for an array of distances (tests, plots, probes outside the step)."""
    alpha = normalisation(kernel, dim, h)
    kid = KERNEL_IDS[KernelName(kernel)]
    return np.array([kernel_value(x / h, alpha, kid) for x in np.ravel(r)]).reshape(np.shape(r))


def kernel_gradients(rij: np.ndarray, h: float, kernel: KernelName, dim: int) -> np.ndarray:
    """grad W for an (M, 3) array of separations r_a - r_b."""
    alpha = normalisation(kernel, dim, h)
    kid = KERNEL_IDS[KernelName(kernel)]
    rij = np.atleast_2d(rij)
    distances = np.linalg.norm(rij, axis=1)
    factors = np.array([gradient_factor(d, h, alpha, kid) if d > 0 else 0.0 for d in distances])
    return rij * factors[:, None]
