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


#: below this |x| = |rho0 g . r_ab / B| the hydrostatic part's (1 + x)^(1/gamma) - 1 is its Taylor series
#: to x^5 (the first term left out, about 0.017 x^6, is below 2e-14 there: 2e-11 kg/m^3 of water) instead
#: of two powers per pair, which took 57 % of the 3D pair loop (dambreak_obstacle3d, dp 0.017 m:
#: 65.8 ms a step against 28.2 ms without diffusion). x is 3e-3 over a support at coefsound 20 and
#: h = 1.73 dp = 0.03 m, and smaller at finer dp.
SERIES_LIMIT = 0.01


@njit(cache=True, inline="always")
def density_differences(kind, density_a, density_b, gravity_dot_r_ab, rho0, b, gamma):
    """(psi_ab, psi_ba) [kg/m^3], the pair's term seen from a and from b;
    gravity_dot_r_ab = g . (r_a - r_b) [m^2/s^2]."""
    psi = density_a - density_b
    if kind != FOURTAKAS:
        return psi, -psi
    x = rho0 * gravity_dot_r_ab / b
    exponent = 1.0 / gamma
    if abs(x) < SERIES_LIMIT:
        # rho0 [(1 +- x)^n - 1] = rho0 (even +- odd), binomial coefficients c1..c5 of n = 1/gamma
        c1 = exponent
        c2 = c1 * (exponent - 1.0) / 2.0
        c3 = c2 * (exponent - 2.0) / 3.0
        c4 = c3 * (exponent - 3.0) / 4.0
        c5 = c4 * (exponent - 4.0) / 5.0
        x2 = x * x
        odd = rho0 * x * (c1 + x2 * (c3 + c5 * x2))
        even = rho0 * x2 * (c2 + c4 * x2)
        return psi - (even + odd), -psi - (even - odd)
    return (psi - rho0 * ((1.0 + x) ** exponent - 1.0),
            -psi - rho0 * ((1.0 - x) ** exponent - 1.0))


@njit(cache=True, inline="always")
def diffusion_contribution(delta_h_c0, psi_ab, r_dot_gradient, r2, eta2, mass_b, density_b):
    return 2.0 * delta_h_c0 * psi_ab * r_dot_gradient / (r2 + eta2) * mass_b / density_b
