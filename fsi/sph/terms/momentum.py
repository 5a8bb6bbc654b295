"""Pressure part of the momentum equation, seed Eq. 5:

    dv_a/dt = - sum_b m_b (P_b / rho_b^2 + P_a / rho_a^2 + Pi_ab) grad_a W_ab + g

The pair coefficient is symmetric in a and b, so the pair forces m_a m_b (...)
grad W are equal and opposite: momentum is conserved to round-off."""
from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def pressure_coefficient(pressure_a, density_a, pressure_b, density_b):
    """P_a / rho_a^2 + P_b / rho_b^2 [Pa m^6 / kg^2]."""
    return pressure_a / (density_a * density_a) + pressure_b / (density_b * density_b)
