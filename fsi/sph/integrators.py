"""Time integrators. They only advance the state from given rates: no physics
here. Fluid particles are moved; every particle's density is advanced (DBC);
boundary positions are set afterwards by their kinematics.

Verlet (DualSPHysics; Monaghan 1989 form):
    v^{n+1}   = v^{n-1} + 2 dt a^n
    r^{n+1}   = r^n + dt (v^n + xsph^n + shift^n) + dt^2 / 2 a^n
    rho^{n+1} = rho^{n-1} + 2 dt D^n
  with a first-order Euler step (v^{n+1} = v^n + dt a^n, rho^{n+1} = rho^n + dt D^n)
  every `verlet_euler_every_steps` steps and on the first step, which keeps the
  two interleaved leapfrog sequences from drifting apart.

Symplectic (position Verlet, drift-kick-drift, as DualSPHysics):
    r^{n+1/2} = r^n + dt/2 (v^n + xsph^n + shift^n),  v^{n+1/2} = v^n + dt/2 a^n,  rho^{n+1/2} = rho^n + dt/2 D^n
    (rates at n + 1/2)
    v^{n+1}   = v^n + dt a^{n+1/2}
    r^{n+1}   = r^n + dt ((v^{n+1} + v^n) / 2 + xsph^{n+1/2} + shift^{n+1/2})
    rho^{n+1} = rho^n + dt D^{n+1/2}

xsph is the XSPH correction (seed Eq. 9) and shift the particle-shifting
velocity (fsi.sph.terms.shifting), an empty array when shifting is off. With
mDBC walls the new velocity and the step's displacement of a fluid particle
driven into a wall lose their part towards it (fsi.sph.terms.no_penetration,
Rates.no_penetration, empty when off).
"""
from __future__ import annotations

from typing import Callable, Protocol

import numpy as np
from numba import njit, prange

from fsi.config import IntegratorName, SPHParameters
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.rates import Rates
from fsi.sph.terms.boundary import boundary_density
from fsi.sph.terms.no_penetration import constrained

FLUID = int(ParticleKind.FLUID)

# evaluate(state, time_s) -> Rates at that state, boundaries placed for that time
RateEvaluation = Callable[[ParticleState, float], Rates]


class Integrator(Protocol):
    def advance(self, state: ParticleState, rates: Rates, time_s: float, dt: float,
                evaluate: RateEvaluation) -> None:
        """Advance state from t to t + dt given the rates at t."""


def euler_step_due(steps_taken: int, every: int) -> bool:
    """Whether Verlet's step after `steps_taken` steps is its first-order Euler
    one: the first, and every `every`-th (0: only the first)."""
    return steps_taken == 0 or (every > 0 and steps_taken % every == 0)


@njit(cache=True, inline="always")
def verlet_particle(i, kind, position, velocity, density, velocity_previous, density_previous,
                    acceleration, density_rate, xsph, shift, constraint, dt, euler, rho0):
    """Particle i's Verlet (or Euler) update, in place; the CPU loop below
    and the GPU path (fsi.sph.gpu) both call it. constraint: mDBC's
    no-penetration rows (Rates.no_penetration), (0, 7) when off."""
    half_dt2 = 0.5 * dt * dt
    rho_new = density[i] + dt * density_rate[i] if euler else density_previous[i] + 2.0 * dt * density_rate[i]
    density_previous[i] = density[i]
    if kind[i] != FLUID:
        density[i] = boundary_density(rho_new, rho0)
        return
    density[i] = rho_new
    v_new = (_verlet_velocity(i, 0, velocity, velocity_previous, acceleration, dt, euler),
             _verlet_velocity(i, 1, velocity, velocity_previous, acceleration, dt, euler),
             _verlet_velocity(i, 2, velocity, velocity_previous, acceleration, dt, euler))
    step = (dt * (velocity[i, 0] + _drift_correction(i, 0, xsph, shift)) + half_dt2 * acceleration[i, 0],
            dt * (velocity[i, 1] + _drift_correction(i, 1, xsph, shift)) + half_dt2 * acceleration[i, 1],
            dt * (velocity[i, 2] + _drift_correction(i, 2, xsph, shift)) + half_dt2 * acceleration[i, 2])
    if constraint.shape[0] > 0:
        v_new, step = constrained(i, constraint, v_new, step, dt)
    for d in range(3):
        position[i, d] += step[d]
        velocity_previous[i, d] = velocity[i, d]
        velocity[i, d] = v_new[d]


@njit(cache=True, inline="always")
def _drift_correction(i, d, xsph, shift):
    """What the position update adds to particle i's velocity on axis d: the
    XSPH correction and, where shifting is on, the shifting velocity."""
    return xsph[i, d] + (shift[i, d] if shift.shape[0] > 0 else 0.0)


@njit(cache=True, inline="always")
def _verlet_velocity(i, d, velocity, velocity_previous, acceleration, dt, euler):
    if euler:
        return float(velocity[i, d]) + dt * acceleration[i, d]
    return float(velocity_previous[i, d]) + 2.0 * dt * acceleration[i, d]


@njit(cache=True, parallel=True)
def _verlet_update(kind, position, velocity, density, velocity_previous, density_previous,
                   acceleration, density_rate, xsph, shift, constraint, dt, euler, rho0):
    for i in prange(position.shape[0]):
        verlet_particle(i, kind, position, velocity, density, velocity_previous, density_previous,
                        acceleration, density_rate, xsph, shift, constraint, dt, euler, rho0)


class VerletIntegrator:
    def __init__(self, parameters: SPHParameters):
        self.parameters = parameters
        self.steps_taken = 0

    def is_euler_step(self) -> bool:
        return euler_step_due(self.steps_taken, self.parameters.verlet_euler_every_steps)

    def advance(self, state, rates, time_s, dt, evaluate) -> None:
        _verlet_update(state.kind, state.position, state.velocity, state.density,
                       state.velocity_previous, state.density_previous,
                       rates.acceleration, rates.density_rate, rates.xsph_velocity, rates.shifting_velocity,
                       rates.no_penetration, dt, self.is_euler_step(),
                       self.parameters.reference_density_kg_m3)
        self.steps_taken += 1


@njit(cache=True, parallel=True)
def _symplectic_predict(kind, position, velocity, density, acceleration, density_rate, xsph, shift, dt, rho0):
    for i in prange(position.shape[0]):
        density[i] += 0.5 * dt * density_rate[i]
        if kind[i] != FLUID:
            density[i] = boundary_density(density[i], rho0)
            continue
        for d in range(3):
            position[i, d] += 0.5 * dt * (velocity[i, d] + _drift_correction(i, d, xsph, shift))
            velocity[i, d] += 0.5 * dt * acceleration[i, d]


@njit(cache=True, parallel=True)
def _symplectic_correct(kind, position, velocity, density, position_start, velocity_start, density_start,
                        acceleration, density_rate, xsph, shift, constraint, dt, rho0):
    for i in prange(position.shape[0]):
        density[i] = density_start[i] + dt * density_rate[i]
        if kind[i] != FLUID:
            density[i] = boundary_density(density[i], rho0)
            continue
        v_new = (velocity_start[i, 0] + dt * acceleration[i, 0], velocity_start[i, 1] + dt * acceleration[i, 1],
                 velocity_start[i, 2] + dt * acceleration[i, 2])
        step = (dt * (0.5 * (v_new[0] + velocity_start[i, 0]) + _drift_correction(i, 0, xsph, shift)),
                dt * (0.5 * (v_new[1] + velocity_start[i, 1]) + _drift_correction(i, 1, xsph, shift)),
                dt * (0.5 * (v_new[2] + velocity_start[i, 2]) + _drift_correction(i, 2, xsph, shift)))
        if constraint.shape[0] > 0:
            v_new, step = constrained(i, constraint, v_new, step, dt)
        for d in range(3):
            position[i, d] = position_start[i, d] + step[d]
            velocity[i, d] = v_new[d]


class SymplecticIntegrator:
    """The start of the step (r^n, v^n, rho^n) is kept in the Verlet history
    arrays for v and rho, which then hold v^n and rho^n as a Verlet step would
    leave them (a run may switch schemes), and in one position array kept
    between steps: no allocation in the step."""

    def __init__(self, parameters: SPHParameters):
        self.parameters = parameters
        self._position_start = np.empty((0, 3))

    def advance(self, state, rates, time_s, dt, evaluate) -> None:
        rho0 = self.parameters.reference_density_kg_m3
        if self._position_start.shape != state.position.shape:      # first step, or particles removed
            self._position_start = np.empty_like(state.position)
        position_start = self._position_start
        position_start[:] = state.position
        velocity_start = state.velocity_previous
        velocity_start[:] = state.velocity
        density_start = state.density_previous
        density_start[:] = state.density
        _symplectic_predict(state.kind, state.position, state.velocity, state.density,
                            rates.acceleration, rates.density_rate, rates.xsph_velocity, rates.shifting_velocity,
                            dt, rho0)
        half = evaluate(state, time_s + 0.5 * dt)
        _symplectic_correct(state.kind, state.position, state.velocity, state.density,
                            position_start, velocity_start, density_start,
                            half.acceleration, half.density_rate, half.xsph_velocity, half.shifting_velocity,
                            half.no_penetration, dt, rho0)


def make_integrator(parameters: SPHParameters) -> Integrator:
    if parameters.integrator is IntegratorName.VERLET:
        return VerletIntegrator(parameters)
    return SymplecticIntegrator(parameters)
