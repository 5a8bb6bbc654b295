"""Laminar viscosity, Lo & Shao (2002), as DualSPHysics's "laminar" option:

    (dv_a/dt)_visc = sum_b m_b 4 nu0 (r_ab . grad_a W_ab) / ((rho_a + rho_b)(r_ab^2 + eta^2)) v_ab

with nu0 the fluid's kinematic viscosity (1e-6 m^2/s for water). Unlike the
artificial viscosity of seed Eq. 6, whose effective viscosity
alpha h c0 / 8 (2D) grows with dp and c0, this one is the physical value, so
drag on a body converges to the real Reynolds number's."""
from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def laminar_factor(nu0, r_dot_grad, density_a, density_b, r2, eta2):
    """The scalar multiplying m_b v_ab."""
    return 4.0 * nu0 * r_dot_grad / ((density_a + density_b) * (r2 + eta2))
