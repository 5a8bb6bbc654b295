"""Density diffusion (delta-SPH) added to the continuity equation:

    D_a = 2 delta h c0 sum_b psi_ab (r_ab . grad_a W_ab) / (r_ab^2 + eta^2) m_b / rho_b

Molteni & Colagrossi (2009), Comput. Phys. Commun. 180:861: psi_ab = rho_a - rho_b
(an SPH Laplacian of density: it smooths the high-frequency pressure noise of
weakly compressible SPH).
Fourtakas, Domínguez, Vacondio & Rogers (2019), Comput. Fluids 190:346:
psi_ab = (rho_a - rho_b) - (rho_a^H - rho_b^H), removing the hydrostatic
density difference so that still water under gravity is not diffused away:
rho_a^H - rho_b^H = rho0 [(1 + rho0 g . r_ab / B)^(1/gamma) - 1] (the inverse
Tait law of the hydrostatic pressure difference rho0 g . (r_a - r_b)).
Applied between fluid particles only (as DualSPHysics does with DBC)."""
from __future__ import annotations

from numba import njit

NONE = 0
MOLTENI_COLAGROSSI = 1
FOURTAKAS = 2


@njit(cache=True, inline="always")
def density_difference(kind, density_a, density_b, gravity_dot_r_ab, rho0, b, gamma):
    """psi_ab [kg/m^3]; gravity_dot_r_ab = g . (r_a - r_b) [m^2/s^2]."""
    psi = density_a - density_b
    if kind == FOURTAKAS:
        hydrostatic = rho0 * ((1.0 + rho0 * gravity_dot_r_ab / b) ** (1.0 / gamma) - 1.0)
        psi -= hydrostatic
    return psi


@njit(cache=True, inline="always")
def diffusion_contribution(delta_h_c0, psi_ab, r_dot_gradient, r2, eta2, mass_b, density_b):
    return 2.0 * delta_h_c0 * psi_ab * r_dot_gradient / (r2 + eta2) * mass_b / density_b
