"""Periodic boundaries (fsi.sph.periodic): a particle's neighbours across
the seam are those of its image, fluid that leaves one face comes back
through the other, a periodic channel driven by a body force develops
Poiseuille's profile (fsi.validation.poiseuille), and bad periodic cases are
refused before any compute."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.build.geometry import box_prism
from fsi.config import ConfigError, SPHParameters
from fsi.sph.neighbors import neighbour_lists
from fsi.sph.particles import ParticleKind
from fsi.sph.periodic import PeriodicAxis, PeriodicImages, wrap_fluid
from fsi.system import Simulation
from fsi.validation.poiseuille import Poiseuille2D


def _channel(dim=2, dp=0.1, length=2.0, periodic=True, tank=False):
    p = SPHParameters(dim=dim, particle_spacing_m=dp, sound_speed_m_s=30.0)
    width = 0.8 if dim == 3 else 0.0     # a period of at least twice the support
    builder = CaseBuilder(p)
    if periodic:
        builder.add_periodic("x", 0.0, length)
        if dim == 3:
            builder.add_periodic("y", 0.0, width)
    builder.add_fluid_block((0, 0, 0), (length, width, 0.5))
    if tank:
        builder.add_tank((0, 0, 0), (length, width, 0.8))
    else:
        builder.add_boundary_block((0, 0, -4 * dp), (length, width, 0))
    return builder


@pytest.mark.parametrize("dim", [2, 3])
def test_a_particle_near_the_seam_has_the_neighbours_of_its_image(dim):
    """With images, the neighbours of every real particle (mapped back to
    the real rows they copy) are those found by the minimum-image distance
    over the real particles alone: the seam is invisible."""
    case = _channel(dim).build("seam")
    state = case.state
    # a radius just short of the support: lattice pairs lie exactly at 2h = sqrt(12) dp
    # in 3D, where a shift by a period rounds either way
    support = 0.999 * case.parameters.support_radius_m
    images = PeriodicImages(case.periodic, support)
    extended = images.extend(state)
    assert extended.count > state.count
    source = np.concatenate([np.arange(state.count), images.sources])
    found = neighbour_lists(extended.position, support)
    periods = np.zeros(3)
    for axis in case.periodic:
        periods[axis.axis] = axis.period_m
    across = 0
    for a in range(state.count):
        separation = state.position - state.position[a]
        for d in range(3):
            if periods[d]:
                separation[:, d] -= periods[d] * np.round(separation[:, d] / periods[d])
        expected = set(np.flatnonzero(np.sum(separation ** 2, axis=1) < support ** 2).tolist()) - {a}
        assert set(source[found[a]].tolist()) == expected, a
        across += int(np.any(source[found[a]] != found[a]))
    assert across > 0                      # some did find neighbours across the seam
    # the images carry their sources' values, shifted by whole periods
    shift = extended.position[state.count:] - state.position[images.sources]
    for d in range(3):
        assert np.allclose(np.abs(shift[:, d]), 0.0) or np.all(np.isin(np.round(np.abs(shift[:, d]), 9),
                                                                       [0.0, round(periods[d], 9)]))
    assert np.array_equal(extended.density[state.count:], state.density[images.sources])


def test_fluid_leaving_one_face_comes_back_through_the_other_with_its_velocity():
    case = _channel().build("wrap")
    state = case.state
    fluid = np.flatnonzero(state.fluid)
    state.position[fluid[0], 0] = 2.03
    state.position[fluid[1], 0] = -0.01
    state.velocity[fluid[0]] = (0.5, 0.0, 0.1)
    assert wrap_fluid(state, case.periodic) == 2
    assert state.position[fluid[0], 0] == pytest.approx(0.03)
    assert state.position[fluid[1], 0] == pytest.approx(1.99)
    assert state.velocity[fluid[0]].tolist() == pytest.approx([0.5, 0.0, 0.1])


def test_a_current_driven_along_a_periodic_channel_keeps_every_particle():
    """A body force along x over a periodic 2D channel: the water flows out
    of x = L and in at x = 0 for 200 steps; no particle is lost, all stay in
    [0, L), and the fluid's mean velocity is about F t (no wall drag yet
    away from the floor)."""
    p_changes = dict(gravity_m_s2=(0.5, 0.0, -9.81))
    builder = _channel()
    builder.parameters = builder.parameters.with_changes(**p_changes)
    case = builder.build("current")
    simulation = Simulation(case)
    fluid_before = case.fluid_count
    for _ in range(200):
        simulation.step()
    state = simulation.state
    x = state.position[state.fluid, 0]
    assert state.fluid.sum() == fluid_before and simulation.removed_fluid == 0
    assert x.min() >= 0.0 and x.max() < 2.0
    mean_u = float(state.velocity[state.fluid, 0].mean())
    assert 0.5 * 0.5 * simulation.time_s < mean_u <= 1.05 * 0.5 * simulation.time_s


def test_a_coarse_poiseuille_channel_reaches_the_analytic_profile():
    """10 particles across, run to L^2 / (2 nu): within 5 % (relative L2) of
    F z (L - z) / (2 nu); with DBC's zero-velocity walls the channel runs
    fast, the no-slip point lying inside the wall."""
    case = Poiseuille2D()
    dp = case.config.channel_width_m / 10
    errors = {}
    for wall, slip in (("mdbc", "no_slip"), ("dbc", "zero")):
        result = Poiseuille2D(wall_treatment=wall, mdbc_slip=slip).run(dp=dp, end_time_s=0.6)
        errors[wall] = result.metrics["profile_error"]
        assert result.metrics["lost_fluid"] == 0
    assert errors["mdbc"] < 0.05 < errors["dbc"]


@pytest.mark.parametrize("axis, length, tank, message", [
    ("y", 2.0, False, "only x can be periodic"),
    ("x", 1.95, False, "not a whole number of dp"),
    ("x", 0.5, False, "shorter than twice the kernel support"),
    ("x", 2.0, True, "a wall across the periodic axis"),
])
def test_a_bad_periodic_case_is_refused_before_any_compute(axis, length, tank, message):
    builder = CaseBuilder(SPHParameters(dim=2, particle_spacing_m=0.1, sound_speed_m_s=30.0))
    builder.add_periodic(axis, 0.0, length)
    builder.add_fluid_block((0, 0, 0), (length, 0, 0.5))
    if tank:
        builder.add_tank((0, 0, 0), (length, 0, 0.8))
    else:
        builder.add_boundary_block((0, 0, -0.4), (length, 0, 0))
    with pytest.raises(ConfigError, match=message):
        Simulation(builder.build("bad"))


def test_only_x_and_y_can_be_periodic():
    with pytest.raises(ConfigError, match="'x' or 'y'"):
        CaseBuilder(SPHParameters(dim=3, particle_spacing_m=0.1, sound_speed_m_s=30.0)).add_periodic("z", 0.0, 1.0)


def test_a_body_at_a_periodic_face_is_refused():
    builder = _channel()
    builder.add_body("log", box_prism(0.4, 0.2, (0.1, 0.0, 0.7)), density_kg_m3=500.0)
    with pytest.raises(ConfigError, match="body 'log' lies within the kernel support of the periodic x faces"):
        Simulation(builder.build("log at the seam"))


def test_a_body_in_a_damping_zone_is_refused():
    builder = _channel(periodic=False, tank=True)
    builder.add_body("float", box_prism(0.4, 0.2, (1.0, 0.0, 0.6)), density_kg_m3=500.0)
    builder.add_damping_zone((0.8, 0.0, 0.0), (1.6, 0.0, 0.0))
    with pytest.raises(ConfigError, match="body 'float' lies in the damping zone"):
        Simulation(builder.build("float in a sponge"))
