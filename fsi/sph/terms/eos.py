"""Tait equation of state, seed Eq. 8:  P = B [(rho / rho0)^gamma - 1],
B = c0^2 rho0 / gamma, and the sound speed c = c0 (rho / rho0)^((gamma - 1) / 2)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def tait_pressure(density, rho0, b, gamma):
    """P [Pa] from density [kg/m^3], in double: (rho/rho0)^gamma - 1 is a
    difference of terms near 1, which single precision would round away."""
    ratio = density / rho0
    if gamma == 7.0:
        # the usual gamma, by multiplication: a general power costs several times more
        cube = ratio * ratio * ratio
        return b * (cube * cube * ratio - 1.0)
    return b * (ratio ** gamma - 1.0)


@njit(cache=True, inline="always")
def sound_speed(density, rho0, c0, gamma):
    """c [m/s] = sqrt(dP/drho) = c0 (rho / rho0)^((gamma - 1) / 2); computed
    where it is needed rather than kept per particle (4 B each)."""
    ratio = density / rho0
    if gamma == 7.0:
        return c0 * ratio * ratio * ratio
    return c0 * ratio ** (0.5 * (gamma - 1.0))


def pressure(density, rho0: float, b: float, gamma: float):
    """In double whatever the density's precision: (rho/rho0)^gamma - 1 is a
    difference of terms near 1, which single precision would round away."""
    return b * ((np.asarray(density, dtype=np.float64) / rho0) ** gamma - 1.0)


def density_from_pressure(pressure_pa, rho0: float, b: float, gamma: float):
    """Inverse of Eq. 8; used for the hydrostatic start."""
    return rho0 * (1.0 + np.asarray(pressure_pa) / b) ** (1.0 / gamma)
