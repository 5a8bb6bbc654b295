"""Monaghan artificial viscosity, seed Eq. 6 (Monaghan 1992):

    Pi_ab = -alpha cbar_ab mu_ab / rhobar_ab   if v_ab . r_ab < 0, else 0,
    mu_ab = h v_ab . r_ab / (r_ab^2 + eta^2),  eta^2 = 0.01 h^2,

with cbar and rhobar the pair means. |mu_ab| also bounds the time step
(Monaghan & Kos 1999), so it is returned for `fsi.sph.timestep`."""
from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def mu(v_dot_r, r2, h, eta2):
    return h * v_dot_r / (r2 + eta2)


@njit(cache=True, inline="always")
def monaghan_pi(mu_ab, sound_a, sound_b, density_a, density_b, alpha):
    if mu_ab >= 0.0:
        return 0.0
    return -alpha * 0.5 * (sound_a + sound_b) * mu_ab / (0.5 * (density_a + density_b))
