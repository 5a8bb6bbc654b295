"""Both integrators are second order: halving dt quarters the error on a
harmonic oscillator (positions, velocities) and a relaxing density."""
import math

import numpy as np
import pytest

from fsi.config import SPHParameters
from fsi.sph.integrators import SymplecticIntegrator, VerletIntegrator
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.rates import Rates

OMEGA = 2.0 * math.pi
RELAX = 3.0
RHO0 = 1000.0


def oscillator_rates(state, time_s=0.0):
    rates = Rates.empty(state.count)
    rates.acceleration[:] = -OMEGA ** 2 * state.position
    rates.density_rate[:] = -RELAX * (state.density - RHO0)
    return rates


def in_double(state):
    """Second order is the scheme's property; seeing it takes errors above the
    round-off of the stored state, whose single-precision density resolves
    only 6e-5 kg/m^3 near 1000 (the finest error here is 3e-6). The kernels
    take either precision."""
    for name in ("velocity", "density", "velocity_previous", "density_previous"):
        setattr(state, name, getattr(state, name).astype(np.float64))
    return state


def final_error(integrator_class, dt, end=0.3, **options):
    # end off an extremum of cos: there a phase error would show at fourth order
    parameters = SPHParameters(dim=3, particle_spacing_m=0.1, sound_speed_m_s=10.0, **options)
    state = in_double(ParticleState.from_arrays(np.array([[1.0, 0.0, 0.5]]), np.zeros((1, 3)), RHO0 + 10.0,
                                                1.0, ParticleKind.FLUID))
    integrator = integrator_class(parameters)
    steps = int(round(end / dt))
    for n in range(steps):
        integrator.advance(state, oscillator_rates(state), n * dt, dt, oscillator_rates)
    exact_position = np.array([1.0, 0.0, 0.5]) * math.cos(OMEGA * end)
    exact_density = RHO0 + 10.0 * math.exp(-RELAX * end)
    return (np.abs(state.position[0] - exact_position).max(), abs(state.density[0] - exact_density))


@pytest.mark.parametrize("integrator_class, options", [
    (SymplecticIntegrator, {}),
    (VerletIntegrator, {"verlet_euler_every_steps": 0}),   # pure leapfrog after the Euler start
])
def test_second_order(integrator_class, options):
    errors = [final_error(integrator_class, dt, **options) for dt in (0.004, 0.002, 0.001)]
    for quantity in range(2):
        ratios = [errors[i][quantity] / errors[i + 1][quantity] for i in range(2)]
        for ratio in ratios:
            assert 3.3 < ratio < 4.8, (quantity, ratios, errors)


def test_verlet_euler_steps_are_counted():
    parameters = SPHParameters(dim=2, particle_spacing_m=0.1, sound_speed_m_s=10.0, verlet_euler_every_steps=40)
    integrator = VerletIntegrator(parameters)
    euler = []
    for _ in range(81):
        euler.append(integrator.is_euler_step())
        integrator.steps_taken += 1
    assert [i for i, e in enumerate(euler) if e] == [0, 40, 80]


def test_verlet_with_euler_steps_stays_accurate():
    """The Euler corrective step every 40 steps costs accuracy only mildly."""
    position_error, _ = final_error(VerletIntegrator, 0.001, verlet_euler_every_steps=40)
    assert position_error < 2e-3


def test_a_symplectic_step_leaves_the_start_of_the_step_in_the_verlet_history():
    """v^n and rho^n, where a Verlet step would leave them, so that a run can
    switch schemes; and the step's position copy is kept from step to step."""
    parameters = SPHParameters(dim=3, particle_spacing_m=0.1, sound_speed_m_s=10.0, integrator="symplectic")
    state = ParticleState.from_arrays(np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.0]]), np.array([[0.0, 2.0, 0.0]] * 2),
                                      RHO0 + 10.0, 1.0, ParticleKind.FLUID)
    integrator = SymplecticIntegrator(parameters)
    kept = None
    for n in range(3):
        velocity_start, density_start = state.velocity.copy(), state.density.copy()
        integrator.advance(state, oscillator_rates(state), n * 0.01, 0.01, oscillator_rates)
        np.testing.assert_array_equal(state.velocity_previous, velocity_start)
        np.testing.assert_array_equal(state.density_previous, density_start)
        assert not np.array_equal(state.velocity, velocity_start)
        kept = kept if kept is not None else integrator._position_start
        assert integrator._position_start is kept
