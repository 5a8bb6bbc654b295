"""A body asleep until wet costs nothing while dry (no pair sums on its
particles, no wrench, the backend holds it), wakes when the water reaches it,
and from then on runs exactly as a body that was never asleep."""
import math

import numpy as np
import pytest

from fsi.bodies.types import BodyState, MassProperties, RigidBodySpec
from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, RunControl, SPHParameters, dam_break_sound_speed
from fsi.build.geometry import box_prism
from fsi.sph.particles import ParticleKind
from fsi.system import Simulation

DP = 0.02


def dam_break_towards_a_box(asleep: bool, box_x_m: float = 0.9, column_m=(0.3, 0.3), held_until_s: float = 0.0):
    p = SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=dam_break_sound_speed(column_m[1]))
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (column_m[0], 0, column_m[1]))
    builder.add_tank((0, 0, 0), (1.2, 0, 0.5))
    builder.add_body("box", box_prism(0.1, 0.1, (box_x_m, 0.0, 0.05 + 0.5 * DP)), density_kg_m3=800.0,
                     asleep_until_wet=asleep, held_until_s=held_until_s)
    return Simulation(builder.build("box in a dam break"))


def test_a_dry_body_is_held_at_rest_and_costs_no_pair_or_coupling_work():
    simulation = dam_break_towards_a_box(asleep=True)
    start = simulation.coupling.specs[0].initial_state
    on_box = simulation.state.kind == ParticleKind.BODY_BOUNDARY
    reference = simulation.state.position[on_box].copy()
    for _ in range(50):
        simulation.step()
    assert not simulation.coupling.awake[0] and math.isnan(simulation.coupling.woken_at_s[0])
    state = simulation.coupling.states[0]
    np.testing.assert_array_equal(state.position_m, start.position_m)
    np.testing.assert_array_equal(state.linear_velocity_m_s, 0.0)
    on_box = simulation.state.kind == ParticleKind.BODY_BOUNDARY
    order = np.argsort(simulation.state.identity[on_box])
    np.testing.assert_array_equal(simulation.state.position[on_box][order], reference)
    rates = simulation.rates
    assert np.all(rates.acceleration[on_box] == 0) and np.all(rates.contact_acceleration[on_box] == 0)
    assert np.all(simulation.coupling.last_forces == 0)


def test_the_water_wakes_the_body_and_moves_it():
    """The surge reaches the box at x = 0.9 m after about 0.35 s; it wakes then, not before, and is pushed."""
    simulation = dam_break_towards_a_box(asleep=True)
    simulation.run(RunControl(end_time_s=0.8))
    woke = simulation.coupling.woken_at_s[0]
    assert 0.2 < woke < 0.6
    state = simulation.coupling.states[0]
    assert state.position_m[0] > simulation.coupling.specs[0].initial_state.position_m[0] + 0.5 * DP


def test_a_body_wet_from_the_start_runs_as_if_it_had_never_slept():
    """Placed in the water column, it wakes in the first evaluation, so the run is the same to the bit."""
    runs = []
    for asleep in (True, False):
        simulation = dam_break_towards_a_box(asleep, box_x_m=0.15, column_m=(0.3, 0.3))
        simulation.run(RunControl(end_time_s=0.05))
        runs.append((simulation.coupling.states[0], simulation.state.position.copy()))
    assert runs[0][0].position_m.tolist() == runs[1][0].position_m.tolist()
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_a_body_held_until_a_time_stays_put_in_the_water_then_moves():
    """In the column from the start (wet at once), held to 0.05 s: not a
    bit of motion before, free after; without the hold it moves at once."""
    simulation = dam_break_towards_a_box(False, box_x_m=0.15, held_until_s=0.05)
    start = simulation.coupling.specs[0].initial_state.position_m.copy()
    while simulation.time_s < 0.045:
        simulation.step()
    assert not simulation.coupling.awake[0]
    np.testing.assert_array_equal(simulation.coupling.states[0].position_m, start)
    simulation.run(RunControl(end_time_s=0.15))
    assert 0.05 <= simulation.coupling.woken_at_s[0] < 0.05 + 2 * simulation.last_dt
    assert np.linalg.norm(simulation.coupling.states[0].position_m - start) > 1e-4
    free = dam_break_towards_a_box(False, box_x_m=0.15)
    assert free.coupling.awake[0]


@pytest.mark.parametrize("hold, velocity, message", [(-1.0, 0.0, "held_until_s must be a time"),
                                                     (math.nan, 0.0, "held_until_s must be a time"),
                                                     (0.5, 1.0, "held until a time must start at rest")])
def test_a_bad_hold_is_refused(hold, velocity, message):
    mass = MassProperties(1.0, np.zeros(3), np.eye(3))
    with pytest.raises(ConfigError, match=message):
        RigidBodySpec("held", mass, BodyState(np.zeros(3), linear_velocity_m_s=(velocity, 0.0, 0.0)),
                      held_until_s=hold)


def test_a_body_asleep_until_wet_must_start_at_rest():
    mass = MassProperties(1.0, np.zeros(3), np.eye(3))
    with pytest.raises(ConfigError, match="must start at rest"):
        RigidBodySpec("moving", mass, BodyState(np.zeros(3), linear_velocity_m_s=(1.0, 0.0, 0.0)),
                      asleep_until_wet=True)


def test_the_wake_state_is_part_of_a_checkpoint():
    simulation = dam_break_towards_a_box(asleep=True)
    saved = simulation.coupling.save_state()
    simulation.coupling.awake[:] = True
    simulation.coupling.woken_at_s[:] = 0.3
    simulation.coupling.load_state(saved | {"awake": np.array([False]), "woken_at_s": np.array([np.nan])})
    assert not simulation.coupling.awake[0] and math.isnan(simulation.coupling.woken_at_s[0])


def test_the_built_in_backend_neither_moves_nor_tests_a_held_body():
    """Asleep bodies are held in the backend too (set_held): no integration,
    no contact pairs; released, the body falls under gravity."""
    simulation = dam_break_towards_a_box(asleep=True)
    adapter = simulation.coupling.adapter
    assert adapter._held == {0}
    adapter.step(1e-3)
    assert adapter.last_contacts == [] or all(0 not in (c.first, c.second) for c in adapter.last_contacts)
    np.testing.assert_array_equal(adapter.state(0).position_m, simulation.coupling.specs[0].initial_state.position_m)
    adapter.set_held(0, False)
    for _ in range(10):
        adapter.step(1e-3)
    assert adapter.state(0).linear_velocity_m_s[2] < 0


def test_pybullet_holds_an_asleep_body_static_and_releases_it():
    pytest.importorskip("pybullet")
    from fsi.bodies.backends import make_adapter
    from fsi.build.geometry import mass_properties

    adapter = make_adapter("pybullet", gravity_m_s2=(0.0, 0.0, -9.81))
    mesh = box_prism(0.1, 0.1, (0.0, 0.0, 1.0))
    mass = mass_properties(mesh, 3, 800.0, None, what="box")
    adapter.add_body(RigidBodySpec("box", mass, BodyState(mass.centre_of_mass_m), geometry=mesh,
                                   asleep_until_wet=True))
    adapter.set_held(0, True)
    for _ in range(20):
        adapter.step(1e-3)
    np.testing.assert_allclose(adapter.state(0).position_m, mass.centre_of_mass_m, atol=1e-12)
    adapter.set_held(0, False)
    for _ in range(20):
        adapter.step(1e-3)
    state = adapter.state(0)
    assert state.linear_velocity_m_s[2] == pytest.approx(-9.81 * 0.02, rel=0.05)


class _BackendWithoutHolding:
    """A backend with all of RigidBodyAdapter but set_held, over the built-in one."""

    name = "plain"

    def __init__(self):
        from fsi.bodies.backends import make_adapter
        self._inner = make_adapter("builtin", gravity_m_s2=(0.0, 0.0, -9.81))

    body_count = property(lambda self: self._inner.body_count)

    def __getattr__(self, attribute):
        if attribute == "set_held":
            raise AttributeError(attribute)
        return getattr(self._inner, attribute)


def test_a_backend_without_a_capability_of_the_protocol_is_refused_naming_it():
    """Holding asleep bodies is part of the protocol, not found by hasattr:
    a backend that lacks it is refused before the run, by name."""
    p = SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=dam_break_sound_speed(0.3))
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0, 0.3)).add_tank((0, 0, 0), (1.2, 0, 0.5))
    builder.add_body("box", box_prism(0.1, 0.1, (0.9, 0.0, 0.05 + 0.5 * DP)), density_kg_m3=800.0,
                     asleep_until_wet=True)
    with pytest.raises(ConfigError, match="'plain' does not implement .*RigidBodyAdapter: it lacks set_held$"):
        Simulation(builder.build("box"), adapter=_BackendWithoutHolding())


def test_an_awake_body_within_the_support_wakes_an_asleep_one_and_only_that_one():
    """Dry boxes far from the water: an awake one sliding on the floor next to
    an asleep one (a gap under the kernel support) wakes it; a third, asleep
    further off, stays asleep."""
    p = SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=dam_break_sound_speed(0.1))
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.1, 0, 0.1)).add_tank((0, 0, 0), (2.0, 0, 0.5))
    z = 0.05 + 0.5 * DP
    gap = 0.5 * p.support_radius_m
    builder.add_body("awake", box_prism(0.1, 0.1, (1.0, 0.0, z)), density_kg_m3=800.0)
    builder.add_body("near", box_prism(0.1, 0.1, (1.1 + gap, 0.0, z)), density_kg_m3=800.0, asleep_until_wet=True)
    builder.add_body("far", box_prism(0.1, 0.1, (1.6, 0.0, z)), density_kg_m3=800.0, asleep_until_wet=True)
    simulation = Simulation(builder.build("three boxes"))
    simulation.step()
    assert simulation.coupling.awake.tolist() == [True, True, False]
    assert simulation.coupling.woken_at_s[1] == 0.0 and math.isnan(simulation.coupling.woken_at_s[2])
