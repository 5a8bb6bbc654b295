"""Continuity equation, seed Eq. 7:  drho_a/dt = sum_b m_b v_ab . grad_a W_ab.

With Dynamic Boundary Conditions boundary particles obey it too, summed over
their fluid neighbours (Crespo et al. 2007)."""
from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def continuity_contribution(mass_b, v_dot_gradient):
    return mass_b * v_dot_gradient
