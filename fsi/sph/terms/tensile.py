"""Tensile-instability correction, Monaghan (2000), J. Comput. Phys. 159:290-311.

An artificial pressure R (f_ab)^n with f_ab = W(r_ab) / W(dp), n = 4, added to
the pressure coefficient of Eq. 5. R_a = eps_neg |P_a| / rho_a^2 where P_a < 0
(eps_neg = 0.2, the value Monaghan recommends), and eps_pos P_a / rho_a^2 where
P_a > 0 (eps_pos = 0.01, his small positive-pressure value, as DualSPHysics
uses it); R_ab = R_a + R_b. It repels particles that would otherwise clump
under tension, which the cubic spline is prone to."""
from __future__ import annotations

from numba import njit

EPSILON_NEGATIVE = 0.2
EPSILON_POSITIVE = 0.01
EXPONENT = 4


@njit(cache=True, inline="always")
def artificial_pressure(pressure, density):
    """R_a [Pa m^6 / kg^2], the units of P / rho^2."""
    coefficient = pressure / (density * density)
    if pressure < 0.0:
        return -EPSILON_NEGATIVE * coefficient
    return EPSILON_POSITIVE * coefficient


@njit(cache=True, inline="always")
def tensile_term(r_a, r_b, kernel_ratio):
    """R_ab f_ab^4, with kernel_ratio = W(r_ab) / W(dp)."""
    f2 = kernel_ratio * kernel_ratio
    return (r_a + r_b) * f2 * f2
