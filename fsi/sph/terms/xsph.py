"""XSPH velocity correction, seed Eq. 9 (Monaghan 1989):

    dr_a/dt = v_a + eps sum_b (m_b / rhobar_ab) v_ba W_ab,   eps = 0.5,

summed over fluid neighbours: particles move with a velocity close to the
mean of their neighbourhood."""
from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def xsph_weight(mass_b, density_a, density_b, w_ab):
    """m_b W_ab / rhobar_ab; multiplied by v_b - v_a and eps by the caller."""
    return mass_b * w_ab / (0.5 * (density_a + density_b))
