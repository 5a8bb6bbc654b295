"""Inlet and outlet buffer zones (fsi.sph.open_boundary): particles convert
at the open planes and every one is counted, a run's summary and HDF5 file
carry the balance, and bad inputs are refused before any compute."""
import math

import h5py
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, SPHParameters
from fsi.run.runner import run_scene
from fsi.run.scene import Scene
from fsi.config import GuardLimits
from fsi.sph.hydrograph import Hydrograph
from fsi.sph.particles import ParticleKind
from fsi.system import Simulation

BUFFER = int(ParticleKind.BUFFER)
DP, DEPTH, LENGTH, SPEED = 0.02, 0.1, 0.4, 0.3


def channel(inlet_velocity=SPEED, outlet_depth=DEPTH, **scheme):
    parameters = SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=10.0, kernel="wendland",
                               wall_treatment="mdbc", mdbc_slip="free_slip", **scheme)
    buffer = math.ceil(parameters.support_radius_m / DP) * DP
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0, 0, 0), (LENGTH, 0, DEPTH))
    builder.add_boundary_block((-2 * buffer, 0, -parameters.wall_layers * DP), (LENGTH + 2 * buffer, 0, 0))
    builder.add_inlet((-buffer, 0, 0), (0, 0, 2 * DEPTH), "+x", velocity_m_s=inlet_velocity, depth_m=DEPTH)
    builder.add_outlet((LENGTH, 0, 0), (LENGTH + buffer, 0, 2 * DEPTH), "+x", depth_m=outlet_depth)
    case = builder.build("channel")
    case.state.velocity[case.state.fluid, 0] = SPEED
    case.state.velocity_previous[:] = case.state.velocity
    return case, buffer


def test_an_inlet_step_of_one_dp_turns_its_front_column_into_fluid_and_refills_its_back():
    case, buffer = channel()
    simulation = Simulation(case)
    state = simulation.state
    inlet = simulation.open_boundaries
    buffers_before = int(np.sum((state.kind == BUFFER) & (state.group == 0)))
    fluid_before = int(state.fluid.sum())
    column = int(round(DEPTH / DP))                      # the inlet is filled to its depth
    assert buffers_before == column * round(buffer / DP)
    inlet.advance(state, DP / SPEED, DP / SPEED)          # the buffer moves one dp downstream
    assert int(state.fluid.sum()) == fluid_before + column
    assert int(np.sum((state.kind == BUFFER) & (state.group == 0))) == buffers_before
    assert inlet.ledger.particles_in == column
    assert inlet.ledger.mass_in_kg == pytest.approx(column * case.parameters.particle_mass_kg)
    buffered = state.position[(state.kind == BUFFER) & (state.group == 0)]
    assert buffered[:, 0].min() > -buffer and buffered[:, 0].max() <= 0.0   # all still inside the zone
    assert len(np.unique(state.identity)) == state.count                     # new particles, new identities


def test_fluid_past_an_outlet_becomes_buffer_and_leaves_past_its_back_face():
    case, buffer = channel()
    simulation = Simulation(case)
    state = simulation.state
    outlet = simulation.open_boundaries
    fluid_before = int(state.fluid.sum())
    last_column = state.fluid & (state.position[:, 0] > LENGTH - DP)
    state.position[last_column, 0] += DP                  # the last fluid column crosses the outlet's plane
    outlet.advance(state, 0.0, 1e-9)
    moved = int(last_column.sum())
    assert outlet.ledger.particles_out == moved
    assert int(state.fluid.sum()) == fluid_before - moved
    count_before, entered_before = state.count, outlet.ledger.particles_in
    outlet_rows = (state.kind == BUFFER) & (state.group == 1)
    state.velocity[outlet_rows] = (1.0, 0.0, 0.0)
    outlet.advance(state, 0.0, 2 * buffer)                # every outlet particle moves past the back face
    assert outlet.ledger.left_run == int(outlet_rows.sum())
    assert not np.any((state.kind == BUFFER) & (state.group == 1))
    # the inlet moved too: each particle it turned into fluid was replaced at its back
    assert state.count == count_before - int(outlet_rows.sum()) + outlet.ledger.particles_in - entered_before


def test_a_channel_run_counts_every_particle_and_writes_the_balance(tmp_path):
    case, _ = channel()
    scene = Scene(name="channel", case=case, config=None, end_time_s=0.3, output_interval_s=None,
                  sample_interval_s=0.05, guards=GuardLimits())
    start = int(case.state.fluid.sum())
    result = run_scene(scene, run_dir=tmp_path)
    flow = result.open_boundaries
    assert result.status == "completed"
    assert flow["particles_in"] > 0 and flow["particles_out"] > 0
    # to the particle: start + in - out - removed = now
    now = round(flow["fluid_mass_end_kg"] / case.parameters.particle_mass_kg)
    assert start + flow["particles_in"] - flow["particles_out"] - result.removed_fluid - result.excluded_fluid == now
    assert abs(flow["mass_balance_kg"]) < 1e-9 * flow["mass_in_kg"]
    # inflow at the rate the inlet imposes: rho0 U h per second, within a column of particles
    columns = SPEED * 0.3 / DP
    assert flow["particles_in"] == pytest.approx(columns * DEPTH / DP, abs=DEPTH / DP)
    with h5py.File(tmp_path / "channel.h5") as h5:
        series = h5["series/open_boundaries"]
        assert series["time_s"][-1] == pytest.approx(result.sim_time_s)
        assert np.all(np.abs(series["mass_balance_kg"][:]) < 1e-9 * flow["mass_in_kg"] + 1e-12)
        assert series["particles_in"][-1] == flow["particles_in"]


def test_a_hydrograph_drives_the_inlet_by_interpolating_its_rows(tmp_path):
    table = tmp_path / "flood.csv"
    table.write_text("# a test flood\nt,u,h\n0,0.1,0.05\n1,0.3,0.1\n")
    hydrograph = Hydrograph.from_csv(table)
    assert hydrograph.velocity(0.5) == pytest.approx(0.2)
    assert hydrograph.depth(0.25) == pytest.approx(0.0625)
    assert hydrograph.depth(5.0) == pytest.approx(0.1)           # held past its last row
    case, _ = channel(inlet_velocity=hydrograph)
    inlet = case.open_boundaries[0]
    assert inlet.velocity.of(0.5) == pytest.approx(0.2)


def hydrograph_file(tmp_path, text):
    path = tmp_path / "h.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("t,u,h\n0,0.1,0.1\n1,0.2,0.1\n1,0.3,0.1\n", "time must increase"),
    ("t,h\n0,0.1\n1,0.2\n", "lacks the column"),
    ("t,u,h\n0,0.1,0.1\n1,0.2,-0.05\n", "depth cannot be negative"),
    ("t,u\n0,0.1\nx,0.2\n", "must be a number"),
])
def test_a_bad_hydrograph_is_refused_naming_its_problem(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        Hydrograph.from_csv(hydrograph_file(tmp_path, text))


def builder():
    return CaseBuilder(SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=10.0))


@pytest.mark.parametrize("call, message", [
    (lambda b: b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+x", velocity_m_s=-0.2, depth_m=0.1), "points out of"),
    (lambda b: b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+x", velocity_m_s=Hydrograph((0, 1), (0.2, -0.1)),
                           depth_m=0.1), "points out of"),
    (lambda b: b.add_inlet((-0.02, 0, 0), (0, 0, 0.2), "+x", velocity_m_s=0.2, depth_m=0.1), "thinner than"),
    (lambda b: b.add_outlet((0.4, 0, 0), (0.42, 0, 0.2), "+x"), "thinner than"),
    (lambda b: b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+y", velocity_m_s=0.2), "x-z plane"),
    (lambda b: b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "up", velocity_m_s=0.2), "flow is one of"),
    (lambda b: b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+x", velocity_m_s=0.2, depth_m=0.3), "above its box"),
    (lambda b: b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+x", velocity_m_s=0.2, depth_m=-0.1), "negative"),
    (lambda b: b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+x", velocity_m_s="fast"), "a number, a function"),
])
def test_a_bad_open_boundary_is_refused_when_added(call, message):
    with pytest.raises(ConfigError, match=message):
        call(builder())


def test_an_inlet_outside_the_domain_and_one_in_a_periodic_case_are_refused_before_the_run():
    from fsi.config import DomainBounds
    b = builder()
    b.add_fluid_block((0, 0, 0), (0.4, 0, 0.1))
    b.add_boundary_block((-0.1, 0, -0.08), (0.5, 0, 0))
    b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+x", velocity_m_s=0.2, depth_m=0.1)
    case = b.build("outside", domain=DomainBounds((0.0, -1.0, -0.1), (0.5, 1.0, 0.5)))
    with pytest.raises(ConfigError, match="outside the domain"):
        Simulation(case)
    b = builder()
    b.add_periodic("x", -0.1, 0.5)
    b.add_fluid_block((0, 0, 0), (0.4, 0, 0.1))
    b.add_boundary_block((-0.1, 0, -0.08), (0.5, 0, 0))
    b.add_inlet((-0.06, 0, 0), (0, 0, 0.2), "+x", velocity_m_s=0.2, depth_m=0.1)
    with pytest.raises(ConfigError, match="open boundaries and periodic"):
        Simulation(b.build("both"))


def test_car_park_takes_an_inflow_hydrograph_instead_of_its_dam_break(tmp_path):
    from fsi.scenarios.car_park import CarParkConfig, build
    scene = build(CarParkConfig(inflow="hydrograph", particle_spacing_m=0.01))
    (inlet,) = scene.case.open_boundaries
    assert inlet.role == "inlet" and inlet.velocity.of(10.0) == pytest.approx(1.5 / math.sqrt(20.0))
    assert inlet.depth.of(10.0) == pytest.approx(0.6 / 20.0)
    assert scene.case.state.fluid.sum() == 1                     # dry but for the first column: no reservoir
    dry = tmp_path / "dry.csv"
    dry.write_text("t,u\n0,0\n1,0.3\n")
    with pytest.raises(ConfigError, match="needs a depth column"):
        build(CarParkConfig(inflow="hydrograph", hydrograph_file=str(dry)))
    with pytest.raises(ConfigError, match="inflow is"):
        build(CarParkConfig(inflow="river"))


def test_a_non_reflecting_outlet_moves_out_at_the_velocity_its_level_gives():
    case, _ = channel(outlet_depth=None)
    simulation = Simulation(case)
    outlet_index = 1
    boundary = simulation.open_boundaries.boundaries[outlet_index]
    boundary.riemann_base = (SPEED, DEPTH)
    g = 9.81
    assert simulation.open_boundaries.riemann_velocity(boundary, DEPTH) == pytest.approx(SPEED)
    higher = simulation.open_boundaries.riemann_velocity(boundary, DEPTH + 0.02)
    assert higher == pytest.approx(SPEED + 2 * (math.sqrt(g * (DEPTH + 0.02)) - math.sqrt(g * DEPTH)))
    simulation.evaluate(simulation.state, 0.0)
    state = simulation.state
    rows = (state.kind == BUFFER) & (state.group == outlet_index)
    assert rows.any()                                # filled at the start to the fluid's level beside it
    level = simulation.open_boundaries.level_m(state, outlet_index, 0.0)
    assert level == pytest.approx(DEPTH, abs=0.5 * DP)
    expected = simulation.open_boundaries.riemann_velocity(boundary, level)
    assert np.allclose(state.velocity[rows, 0], expected) and np.allclose(state.velocity[rows, 2], 0.0)


def test_a_non_reflecting_outlet_with_a_depth_too_is_refused():
    with pytest.raises(ConfigError, match="not both"):
        builder().add_outlet((0.4, 0, 0), (0.46, 0, 0.2), "+x", depth_m=0.1, non_reflecting=(0.3, 0.1))
    with pytest.raises(ConfigError, match="base depth must be positive"):
        builder().add_outlet((0.4, 0, 0), (0.46, 0, 0.2), "+x", non_reflecting=(0.3, 0.0))


def test_three_gauges_separate_the_waves_by_least_squares_where_one_pair_is_singular():
    """Mansard & Funke: three gauges, the first two a half wavelength apart
    (where two gauges alone cannot tell the waves apart), with noise."""
    from fsi.run.wave_separation import incident_and_reflected_array
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 4.0, 400)
    omega, k = 2 * math.pi, 5.0
    x = np.array([1.0, 1.0 + math.pi / k, 1.0 + 1.3 * math.pi / k])
    eta = np.array([0.02 * np.cos(omega * t - k * xj + 0.4) + 0.01 * np.cos(omega * t + k * xj - 0.2)
                    + 2e-4 * rng.standard_normal(len(t)) for xj in x])
    incident, reflected = incident_and_reflected_array(t, eta, omega, k, x)
    assert abs(incident) == pytest.approx(0.02, rel=0.01) and abs(reflected) == pytest.approx(0.01, rel=0.02)
    assert math.atan2(incident.imag, incident.real) == pytest.approx(0.4, abs=0.01)


def test_two_gauges_separate_an_incident_from_a_reflected_wave():
    from fsi.run.wave_separation import reflection_two_gauges
    t = np.linspace(0.0, 4.0, 400)
    omega, k = 2 * math.pi, 5.0
    for reflection in (0.05, 0.3, 1.0):
        def eta(x):
            return 0.015 * np.cos(omega * t - k * x) + reflection * 0.015 * np.cos(omega * t + k * x + 0.7) + 0.001
        found, incident, reflected = reflection_two_gauges(t, eta(1.0), eta(1.0 + math.pi / (2 * k)), omega, k,
                                                           1.0, 1.0 + math.pi / (2 * k))
        assert found == pytest.approx(reflection, rel=1e-6)
        assert incident == pytest.approx(0.015, rel=1e-6)
