"""A damping zone (fsi.sph.terms.damping) reduces the fluid's velocity by the
quadratic ramp it states, nowhere else, and absorbs the motion of water
that runs into it."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, RunControl, SPHParameters, dam_break_sound_speed
from fsi.sph.particles import ParticleKind
from fsi.sph.terms.damping import DampingZone, damp_velocities
from fsi.system import Simulation


def test_the_reduction_follows_the_quadratic_ramp_and_stops_past_the_overlimit():
    zone = DampingZone((1.0, 0.0, 0.0), (1.5, 0.0, 0.0), overlimit_m=0.2, reduction_per_s=10.0)
    x = np.array([0.9, 1.0, 1.125, 1.25, 1.5, 1.6, 1.7, 1.75])
    position = np.column_stack([x, np.zeros_like(x), np.full_like(x, 0.3)])
    velocity = np.tile(np.array([2.0, 0.0, -1.0], dtype=np.float32), (len(x), 1))
    kind = np.full(len(x), int(ParticleKind.FLUID), dtype=np.int8)
    kind[-2] = int(ParticleKind.FIXED_BOUNDARY)           # walls are never damped
    dt = 1e-3
    damp_velocities(position, velocity, kind, np.asarray(zone.start_m), zone.normal, zone.length_m,
                    zone.overlimit_m, dt * zone.reduction_per_s)
    ramp = np.array([0.0, 0.0, 0.0625, 0.25, 1.0, 1.0, 0.0, 0.0])   # (s / L)^2, 1 past the end, 0 past overlimit
    ramp[-2] = 0.0
    expected = 2.0 * (1.0 - dt * 10.0 * ramp)
    np.testing.assert_allclose(velocity[:, 0], expected, rtol=1e-6)
    np.testing.assert_allclose(velocity[:, 2], -expected / 2.0, rtol=1e-6)
    np.testing.assert_allclose(zone.reduction(position)[:-2], ramp[:-2])


def test_a_zone_turned_any_way_damps_along_its_own_normal():
    """A zone whose normal points down -x damps the water at smaller x."""
    zone = DampingZone((1.0, 0.0, 0.0), (0.5, 0.0, 0.0))
    assert zone.reduction(np.array([[0.75, 0.0, 0.0], [1.25, 0.0, 0.0]])).tolist() == [0.25, 0.0]


@pytest.mark.parametrize("changes, message", [
    ({"end_m": (1.0, 0.0, 0.0)}, "must differ from its start_m"),
    ({"reduction_per_s": 0.0}, "reduction_per_s must be positive"),
    ({"overlimit_m": -0.1}, "overlimit_m must be >= 0"),
    ({"end_m": (1.0, 0.0)}, "finite \\(x, y, z\\) points"),
])
def test_a_bad_zone_is_refused_naming_the_value(changes, message):
    values = {"start_m": (1.0, 0.0, 0.0), "end_m": (1.5, 0.0, 0.0), **changes}
    with pytest.raises(ConfigError, match=message):
        DampingZone(**values)


def _sloshing_dam_break(damped: bool):
    """A dam break in a 2D tank; with a damping zone over the tank's far half."""
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=dam_break_sound_speed(0.3))
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0, 0.3)).add_tank((0, 0, 0), (1.2, 0, 0.5))
    if damped:
        builder.add_damping_zone((0.6, 0.0, 0.0), (1.0, 0.0, 0.0), overlimit_m=0.3)
    return Simulation(builder.build("damped" if damped else "free"))


def test_water_running_into_a_damping_zone_is_brought_to_rest_and_none_is_lost():
    """The bore reaches the zone by about 0.4 s. By 1.2 s, without the zone,
    it has hit the far wall and runs back; with it, the water in the zone is
    nearly still and the fluid's kinetic energy is a fraction of the free
    run's. No particle is lost either way."""
    runs = {}
    for damped in (False, True):
        simulation = _sloshing_dam_break(damped)
        summary = simulation.run(RunControl(end_time_s=1.2))
        state = simulation.state
        fluid = state.fluid
        speed2 = np.sum(state.velocity[fluid].astype(float) ** 2, axis=1)
        in_zone = state.position[fluid, 0] > 0.8
        runs[damped] = (summary, float(np.sum(state.mass[fluid] * speed2)), float(np.sqrt(speed2[in_zone].mean())))
    (free, free_energy, free_zone_speed), (damped, damped_energy, damped_zone_speed) = runs[False], runs[True]
    assert free.status == damped.status == "completed"
    assert free.removed_fluid == damped.removed_fluid == 0 and damped.leaked_fluid == 0
    assert damped_energy < 0.5 * free_energy
    assert damped_zone_speed < 0.5 * free_zone_speed
