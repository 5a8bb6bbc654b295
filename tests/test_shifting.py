"""Fickian particle shifting (fsi.sph.terms.shifting, Lind et al. 2012): it moves
particles from where they crowd to where they are sparse, leaves a regular
lattice, still water and the free surface alone, and reaches the position
update of both integrators."""
import argparse

import numpy as np
import pytest

from fsi.build.boxes import lattice
from fsi.cli import _add_scheme_arguments, _scheme_options
from fsi.config import ConfigError, SPHParameters
from fsi.sph.kernels import kernel_values
from fsi.sph.integrators import SymplecticIntegrator, VerletIntegrator
from fsi.sph.neighbors import CellList
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.rates import FluidRates, Rates
from fsi.sph.terms.shifting import FREE_SURFACE_DIVERGENCE
from fsi.validation import get_case

DP = 0.01
SPEED = 0.5                      # m/s, every particle's (shifting scales with |v|)


def fluid_block(dim, cells=10, coefficient=2.0, velocity=(SPEED, 0.0, 0.0)):
    """A block of fluid particles, cells x (cells) x cells, all moving at `velocity`."""
    parameters = SPHParameters(dim=dim, particle_spacing_m=DP, sound_speed_m_s=10.0,
                               shifting_coefficient=coefficient)
    upper = (cells * DP, cells * DP if dim == 3 else 0.0, cells * DP)
    position = lattice((0, 0, 0), upper, DP, dim)
    state = ParticleState.from_arrays(position, np.tile(velocity, (len(position), 1)), 1000.0,
                                      parameters.particle_mass_kg, ParticleKind.FLUID)
    return parameters, state


def shift_of(parameters, state) -> Rates:
    cells = CellList.build(state.position, parameters.support_radius_m, state.kind)
    return FluidRates(parameters)(state, cells)


def centre_index(state):
    """A particle beside the block's centre (the centre itself falls between lattice sites)."""
    return int(np.argmin(np.linalg.norm(state.position - state.position.mean(axis=0), axis=1)))


@pytest.mark.parametrize("dim", [2, 3])
def test_the_divergence_of_position_is_the_dimension_inside_and_falls_at_the_free_surface(dim):
    parameters, state = fluid_block(dim)
    rates = shift_of(parameters, state)
    divergence = rates.position_divergence
    span = state.position.max(axis=0)
    inside = np.all((state.position[:, [0, 2]] > 2.5 * DP) & (state.position[:, [0, 2]] < span[[0, 2]] - 2.5 * DP),
                    axis=1)
    if dim == 3:
        inside &= (state.position[:, 1] > 2.5 * DP) & (state.position[:, 1] < span[1] - 2.5 * DP)
    assert inside.sum() > 0
    # on a lattice the SPH sum of -V r . grad W reproduces dim within the kernel's quadrature error
    np.testing.assert_allclose(divergence[inside], dim, rtol=0.02)
    corners = np.all((state.position < 0.6 * DP) | (state.position > span - 0.6 * DP), axis=1) \
        if dim == 3 else (np.abs(state.position[:, 0] - 0.5 * DP) < 1e-9) & (np.abs(state.position[:, 2] - 0.5 * DP) < 1e-9)
    assert np.all(divergence[corners] < FREE_SURFACE_DIVERGENCE[dim])
    # free-surface particles are not shifted, even though grad C is largest there
    below = divergence < FREE_SURFACE_DIVERGENCE[dim]
    assert below.sum() > 0
    assert np.all(rates.shifting_velocity[below] == 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_regular_lattice_is_not_shifted_and_a_displaced_particle_is_shifted_back(dim):
    parameters, state = fluid_block(dim)
    centre = centre_index(state)
    regular = shift_of(parameters, state).shifting_velocity[centre].copy()
    # by symmetry grad C vanishes on a lattice: only round-off is left
    assert np.max(np.abs(regular)) < 1e-9 * SPEED
    state.position[centre, 0] += 0.2 * DP
    shifted = shift_of(parameters, state).shifting_velocity[centre]
    assert shifted[0] < 0.0                                  # back towards its lattice site
    assert abs(shifted[2]) < 1e-6 * abs(shifted[0])
    # its magnitude is A h |v| |grad C|: proportional to A and to the speed
    parameters_half, state_half = fluid_block(dim, coefficient=1.0, velocity=(0.0, 0.0, 2.0 * SPEED))
    state_half.position[centre, 0] += 0.2 * DP
    assert shift_of(parameters_half, state_half).shifting_velocity[centre, 0] == pytest.approx(shifted[0], rel=1e-5)


def test_still_fluid_is_not_shifted():
    parameters, state = fluid_block(2, velocity=(0.0, 0.0, 0.0))
    state.position[centre_index(state), 0] += 0.2 * DP
    assert np.all(shift_of(parameters, state).shifting_velocity == 0.0)


def test_shifting_evens_out_a_disordered_lattice():
    """Repeated shifts take a randomly perturbed lattice towards uniform spacing:
    the spread of the particles' kernel sums (their SPH number density) falls."""
    parameters, state = fluid_block(2, cells=20)
    rng = np.random.default_rng(3)
    state.position[:, [0, 2]] += rng.uniform(-0.15, 0.15, size=(state.count, 2)) * DP
    inside = np.all((state.position[:, [0, 2]] > 4 * DP) & (state.position[:, [0, 2]] < 16 * DP), axis=1)

    def spread():
        distance = np.linalg.norm(state.position[inside][:, None, :] - state.position[None, :, :], axis=2)
        sums = kernel_values(distance, parameters.smoothing_length_m, parameters.kernel, 2).sum(axis=1)
        return np.std(sums) / np.mean(sums)

    before = spread()
    dt = parameters.cfl_number * parameters.smoothing_length_m / parameters.sound_speed_m_s   # the Courant step
    for _ in range(50):
        state.position += dt * shift_of(parameters, state).shifting_velocity
    after = spread()
    assert after < 0.3 * before                 # measured 0.035 -> 0.008


def test_shifting_off_keeps_no_shifting_arrays():
    parameters, state = fluid_block(2, coefficient=0.0)
    rates = shift_of(parameters, state)
    assert rates.shifting_velocity.shape == (0, 3) and rates.position_divergence.shape == (0,)


@pytest.mark.parametrize("integrator_class", [VerletIntegrator, SymplecticIntegrator])
def test_both_integrators_move_particles_by_the_shift(integrator_class):
    parameters = SPHParameters(dim=3, particle_spacing_m=DP, sound_speed_m_s=10.0, shifting_coefficient=2.0)
    state = ParticleState.from_arrays(np.zeros((2, 3)), np.array([[1.0, 0, 0], [1.0, 0, 0]]), 1000.0, 1.0,
                                      [ParticleKind.FLUID, ParticleKind.FIXED_BOUNDARY])
    rates = Rates.empty(2, shifting=True)
    rates.shifting_velocity[:] = (0.0, 0.0, 0.25)

    def evaluate(_state, _time):
        return rates

    dt = 1e-3
    integrator_class(parameters).advance(state, rates, 0.0, dt, evaluate)
    np.testing.assert_allclose(state.position[0], (dt * 1.0, 0.0, dt * 0.25), rtol=1e-6)
    np.testing.assert_array_equal(state.position[1], 0.0)          # boundaries follow their kinematics


@pytest.mark.parametrize("changes, message", [
    ({"shifting_coefficient": -1.0}, "shifting_coefficient"),
    ({"shifting_coefficient": 10.0}, "shifting_coefficient"),
    ({"shifting_coefficient": float("nan")}, "shifting_coefficient"),
    ({"shifting_free_surface_divergence": 2.5}, "shifting_free_surface_divergence"),
    ({"shifting_free_surface_divergence": 0.0}, "shifting_free_surface_divergence"),
])
def test_bad_shifting_settings_are_clear_errors(changes, message):
    with pytest.raises(ConfigError, match=message):
        SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=10.0, **changes)


def test_the_shifting_option_reaches_a_validation_case():
    parser = argparse.ArgumentParser()
    _add_scheme_arguments(parser)
    options = _scheme_options(parser.parse_args(["--shifting", "2"]))
    assert options == {"shifting_coefficient": 2.0}
    assert get_case("block_sinking", **options).build(0.004).parameters.shifting_coefficient == 2.0
    assert get_case("block_sinking").build(0.004).parameters.shifting_coefficient == 0.0
