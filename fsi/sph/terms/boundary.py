"""Dynamic Boundary Conditions (Crespo, Gómez-Gesteira & Dalrymple 2007).

Boundary particles take part in the continuity equation and the equation of
state like fluid, but their positions are not moved by the momentum equation:
they are fixed, follow a prescribed motion, or follow a rigid body.
Their density is not let fall below rho0: a negative wall pressure would pull
fluid onto the wall."""
from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def boundary_density(density, rho0):
    """A boundary particle's density after an update [kg/m^3]: never below rho0."""
    return max(density, rho0)
