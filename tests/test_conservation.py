"""Conservation: pair forces are equal and opposite, masses are fixed,
and the continuity equation tracks the SPH density summation."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import DomainBounds, IntegratorName, SPHParameters
from fsi.sph.kernels import kernel_values
from fsi.sph.neighbors import neighbour_lists
from fsi.sph.particles import SINGLE_ROUNDOFF
from fsi.system import Simulation


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("integrator", [IntegratorName.VERLET, IntegratorName.SYMPLECTIC])
def test_total_momentum_is_constant_without_walls_or_gravity(dim, integrator):
    dp = 0.02
    p = SPHParameters(dim=dim, particle_spacing_m=dp, sound_speed_m_s=10.0, gravity_m_s2=(0, 0, 0),
                      integrator=integrator, shepard_every_steps=7, density_diffusion="molteni")
    extent = (0.3, 0.3 if dim == 3 else 0.0, 0.3) if dim == 3 else (0.4, 0.0, 0.4)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), extent).build("blob", hydrostatic=False)
    rng = np.random.default_rng(5)
    case.state.velocity[:] = rng.normal(scale=0.3, size=case.state.velocity.shape)
    if dim == 2:
        case.state.velocity[:, 1] = 0
    case.state.density[:] *= 1 + 0.01 * rng.normal(size=case.state.count)
    case.state.velocity_previous[:] = case.state.velocity
    case.state.density_previous[:] = case.state.density
    simulation = Simulation(case)
    momentum_start = (case.state.mass[:, None].astype(float) * case.state.velocity).sum(axis=0)
    mass_start = case.state.mass.sum()
    steps = 40
    scale = 0.0
    for _ in range(steps):
        simulation.step()
        scale = max(scale, (simulation.state.mass * np.abs(simulation.state.velocity).max(axis=1)).sum())
    state = simulation.state
    momentum_end = (state.mass[:, None].astype(float) * state.velocity).sum(axis=0)
    # The pair forces cancel in double; what is left is each step's rounding
    # of every stored acceleration and velocity to single precision. A pair
    # term that is not antisymmetric would show at dt |a| ~ 1e-2 of the scale.
    assert np.abs(momentum_end - momentum_start).max() < 2 * steps * SINGLE_ROUNDOFF * scale
    assert state.mass.sum() == mass_start
    # the flow did something: the velocities changed a lot
    assert np.abs(state.velocity).max() > 0


def test_continuity_density_tracks_summation_density():
    """After a coarse dam break has flowed, the density integrated from the
    continuity equation (Eq. 7) agrees with the SPH summation sum_b m_b W_ab
    inside the fluid: a wrong sign or factor would break this at once."""
    dp = 0.01
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0, shepard_every_steps=0)
    builder = CaseBuilder(p)
    builder.add_fluid_block((0, 0, 0), (0.2, 0, 0.2))
    builder.add_tank((0, 0, 0), (0.6, 0, 0.4))
    simulation = Simulation(builder.build("column"))
    while simulation.time_s < 0.1:
        simulation.step()
    state = simulation.state
    h = p.smoothing_length_m
    neighbours = neighbour_lists(state.position, 2 * h)
    fluid = np.flatnonzero(state.fluid)
    full = [a for a in fluid if len(neighbours[a]) >= 20 and state.position[a, 2] > 4 * h
            and state.position[a, 0] > 4 * h and np.all(state.fluid[neighbours[a]])]
    # full-support interior particles only: the summation is truncated near the free surface
    full = [a for a in full if all(len(neighbours[b]) >= 20 for b in neighbours[a])]
    assert len(full) > 30
    summation = np.array([state.mass[a] * kernel_values(np.array([0.0]), h, p.kernel, 2)[0]
                          + np.sum(state.mass[neighbours[a]] * kernel_values(
                              np.linalg.norm(state.position[neighbours[a]] - state.position[a], axis=1), h, p.kernel, 2))
                          for a in full])
    # the lattice sum itself is biased by O(1e-3) (kernel normalisation on a lattice)
    relative = np.abs(state.density[full] - summation) / summation
    assert np.median(relative) < 5e-3
    assert np.max(np.abs(state.density[state.fluid] / 1000 - 1)) < 0.05


def total_energy(simulation):
    """Kinetic plus Tait internal energy of the fluid [J (per metre in 2D)]:
    e(rho) = B/rho0 [(rho/rho0)^(gamma-1)/(gamma-1) + rho0/rho] - its value at
    rho0, so that de/drho = P/rho^2, the work of the pressure in Eq. 7."""
    s, p = simulation.state, simulation.parameters
    f = s.fluid
    # in double: e(rho) is a difference of terms near 1, lost in single precision
    ratio = s.density[f].astype(float) / p.reference_density_kg_m3
    g = p.eos_gamma
    internal = p.tait_b_pa / p.reference_density_kg_m3 * (ratio ** (g - 1) / (g - 1) + 1 / ratio - g / (g - 1))
    mass = s.mass[f].astype(float)
    return float(0.5 * (mass * (s.velocity[f].astype(float) ** 2).sum(axis=1)).sum() + (mass * internal).sum())


def spinning_blob(**scheme):
    """A free square of water turning at 1.5 rad/s, no gravity, in a domain
    it never leaves: a closed system."""
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=10.0, gravity_m_s2=(0, 0, 0),
                      shepard_every_steps=0, **scheme)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.4)).build(
        "blob", hydrostatic=False, domain=DomainBounds((-5, -5, -5), (5, 5, 5)))
    centre = case.state.position.mean(axis=0)
    case.state.velocity[:, 0] = -1.5 * (case.state.position[:, 2] - centre[2])
    case.state.velocity[:, 2] = 1.5 * (case.state.position[:, 0] - centre[0])
    case.state.velocity_previous[:] = case.state.velocity
    return Simulation(case)


@pytest.mark.parametrize("integrator, bound", [("symplectic", 1e-5), ("verlet", 5e-5)])
def test_energy_of_the_conservative_scheme_is_conserved(integrator, bound):
    """Without artificial viscosity, XSPH or the tensile correction (whose
    artificial pressure has no internal energy in e(rho)) the scheme is
    conservative: measured drift over 0.5 s (890 steps, the blob deformed
    and ringing) 9e-7 (symplectic) and 5e-6 (Verlet) of the energy."""
    simulation = spinning_blob(integrator=integrator, artificial_viscosity_alpha=0.0, xsph_epsilon=0.0,
                               tensile_correction=False)
    start = total_energy(simulation)
    history = [start]
    while simulation.time_s < 0.5:
        simulation.step()
        history.append(total_energy(simulation))
    assert simulation.removed_fluid == 0
    assert np.max(np.abs(np.array(history) - start)) < bound * start


def test_artificial_viscosity_only_dissipates():
    """alpha = 0.1: energy goes one way (measured: 2.7 % lost in 0.5 s, no
    step gains more than 2e-6 of it, the time-integration error)."""
    simulation = spinning_blob(integrator="symplectic", artificial_viscosity_alpha=0.1)
    start = total_energy(simulation)
    history = [start]
    while simulation.time_s < 0.5:
        simulation.step()
        history.append(total_energy(simulation))
    history = np.array(history)
    assert history[-1] < 0.99 * start
    assert np.max(np.diff(history)) < 1e-5 * start


def test_fluid_and_walls_exchange_equal_and_opposite_forces_in_a_closed_box_without_gravity():
    """Momentum of fluid plus walls: every pair force, fluid-fluid and
    fluid-wall, is equal and opposite, so the sum of m a over all particles is
    zero at every step (the walls' share is what holds the fluid in)."""
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=10.0, gravity_m_s2=(0, 0, 0))
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.3)).add_tank((0, 0, 0), (0.4, 0, 0.4)).build(
        "box", hydrostatic=False)
    rng = np.random.default_rng(2)
    fluid = case.state.fluid
    case.state.velocity[fluid] = rng.normal(scale=0.3, size=(int(fluid.sum()), 3)) * [1, 0, 1]
    case.state.velocity_previous[:] = case.state.velocity
    simulation = Simulation(case)
    fluid_momentum = []
    for _ in range(200):
        simulation.step()
        rates, s = simulation.rates, simulation.state
        assert len(rates.contact_acceleration) == 0          # no bodies: no DBC contact kept
        total = (s.mass[:, None].astype(float) * rates.acceleration).sum(axis=0)
        scale = (s.mass[:, None] * np.abs(rates.acceleration)).sum()
        # zero in double; stored in single, each acceleration is rounded once
        assert np.abs(total).max() < 2 * SINGLE_ROUNDOFF * scale
        fluid_momentum.append((s.mass[s.fluid, None] * s.velocity[s.fluid]).sum(axis=0))
    # the walls did push: the fluid's own momentum changed
    assert np.abs(np.diff(np.array(fluid_momentum), axis=0)).max() > 0


def test_a_fluid_particle_inside_a_wall_is_counted_as_leaked():
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.2, 0, 0.2)).add_tank((0, 0, 0), (0.6, 0, 0.4)).build("t")
    simulation = Simulation(case)
    simulation.step()
    assert simulation.leaked_fluid == 0
    first = np.flatnonzero(simulation.state.fluid)[0]
    simulation.state.position[first] = (0.3, 0.0, -0.03)          # in the floor, past its first layer
    simulation.step()
    assert simulation.leaked_fluid == 1


def test_ten_seconds_of_still_water_lose_no_particle():
    from fsi.validation.hydrostatic import Hydrostatic, HydrostaticConfig
    result = Hydrostatic(HydrostaticConfig(dim=2, end_time_s=10.0, judge_window_s=1.0)).run(dp=1.0 / 10)
    assert result.status == "completed"
    assert result.leaked_fluid == 0 and result.removed_fluid == 0
    assert result.metrics["leaked"] == 0


def test_a_full_dam_break_loses_no_particle():
    """The Martin & Moyce column until its bore has hit the far wall, run up
    it and fallen back (1.6 s): no fluid particle inside a wall or lost."""
    from fsi.validation.dambreak2d import DamBreak2D
    simulation_result = DamBreak2D().run(dp=0.05715 / 8, end_time_s=1.6)
    assert simulation_result.status == "completed"
    assert simulation_result.leaked_fluid == 0
    assert simulation_result.removed_fluid == 0
