"""Variable time step, Monaghan & Kos (1999) as DualSPHysics applies it:

    dt_f  = min_a sqrt(h / |f_a|)                          (force condition)
    dt_cv = min_a h / (c_a + max_b |mu_ab|)                (Courant + viscous)
    dt    = CFL min(dt_f, dt_cv)
    dt    = min(dt, 0.125 h^2 / nu0)                       (laminar viscosity, Morris et al. 1997, Eq. 28)

The last is the explicit diffusion limit of the laminar term
(fsi.sph.terms.laminar): the flows it governs (a Poiseuille channel) are
diffusion-dominated and run with the symplectic integrator, since Verlet's
leapfrog v^{n+1} = v^{n-1} + 2 dt a^n amplifies a diffusion mode at any dt
(measured on the Poiseuille channel at 20 particles across: Verlet blew up
at 3e-4 s, a half of the limit, and held at 1e-4 s only by its Euler steps).

f_a over fluid particles (gravity included); c_a + max_b |mu_ab| over all
particles that interact (Rates.signal_speed)."""
from __future__ import annotations

import math

from numba import njit, prange

from fsi.config import SPHParameters
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.rates import Rates

FLUID = int(ParticleKind.FLUID)
#: the largest nu0 dt / h^2 of an explicit step of the laminar term (Morris et al. 1997)
VISCOUS_NUMBER = 0.125


@njit(cache=True, parallel=True)
def _limits(kind, acceleration, signal_speed):
    """max |f_a|^2 over fluid particles, max (c_a + max_b |mu_ab|) over all."""
    force2 = 0.0
    signal = 0.0
    nonfinite = 0
    for i in prange(kind.shape[0]):
        speed = signal_speed[i]
        f2 = acceleration[i, 0] ** 2 + acceleration[i, 1] ** 2 + acceleration[i, 2] ** 2 if kind[i] == FLUID else 0.0
        if not (math.isfinite(speed) and math.isfinite(f2)):
            nonfinite += 1
            continue
        signal = max(signal, speed)
        force2 = max(force2, f2)
    if nonfinite:
        return math.nan, math.nan       # the dt guard then names the blow-up
    return force2, signal


def stable_time_step(parameters: SPHParameters, state: ParticleState, rates: Rates) -> float:
    """dt [s]; the fixed step where the parameters give one."""
    if parameters.fixed_time_step_s is not None:
        return parameters.fixed_time_step_s
    force2, signal = _limits(state.kind, rates.acceleration, rates.signal_speed)
    return time_step_from_limits(parameters, force2, signal)


def time_step_from_limits(parameters: SPHParameters, force2: float, signal: float) -> float:
    """dt [s] from max |f_a|^2 over fluid [m^2/s^4] and max (c_a + max_b
    |mu_ab|) [m/s] (the CPU's _limits, or the GPU path's reduction)."""
    h = parameters.smoothing_length_m
    if not math.isfinite(signal) or signal <= 0.0:
        return math.nan                 # a non-finite rate (or nothing that interacts): the dt guard names it
    f_max = math.sqrt(force2)
    dt_force = math.sqrt(h / f_max) if f_max > 0 else math.inf
    dt_courant = h / signal
    dt = parameters.cfl_number * min(dt_force, dt_courant)
    if parameters.laminar_viscosity_m2_s > 0.0:
        dt = min(dt, VISCOUS_NUMBER * h * h / parameters.laminar_viscosity_m2_s)
    return dt
