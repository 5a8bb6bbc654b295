"""mDBC (English et al. 2021): wall densities extrapolated from ghost nodes."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from dataclasses import replace

from fsi.config import ConfigError, SPHParameters
from fsi.build.geometry import box_prism
from fsi.sph.neighbors import CellList
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.rates import FluidRates
from fsi.system import Simulation
from fsi.sph.terms.eos import density_from_pressure, pressure
from fsi.sph.terms.mdbc import apply_mdbc


def test_ghost_nodes_mirror_through_the_wall_surface():
    p = SPHParameters(dim=2, particle_spacing_m=0.1, sound_speed_m_s=20.0, wall_treatment="mdbc")
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (1, 0, 1)).add_tank((0, 0, 0), (1, 0, 1.2)).build("t")
    s = case.state
    wall = s.kind == ParticleKind.FIXED_BOUNDARY
    ghosts = s.position[wall] + s.ghost_offset[wall]
    # every ghost lies inside the tank or above its walls' crest, at the same distance from the wall as its particle
    assert np.all(((ghosts[:, 0] > 0) & (ghosts[:, 0] < 1) & (ghosts[:, 2] > 0)) | (ghosts[:, 2] > 1.2))
    floor = wall & (s.position[:, 0] > 0) & (s.position[:, 0] < 1)
    np.testing.assert_allclose(s.position[floor, 2] + s.ghost_offset[floor, 2], -s.position[floor, 2])
    np.testing.assert_allclose(s.ghost_offset[s.fluid], 0.0)


def test_a_tanks_crest_is_a_surface_its_top_rows_mirror_up_through():
    """Water that overtops a wall rests on its crest: the wall particles
    nearer the crest than the tank's inside mirror up through it (without,
    water sank into the far wall's crest in dambreak_box3d, free slip); the
    inner layer's top particle, as near both, through the edge."""
    dp = 0.1
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0, wall_treatment="mdbc")
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (1, 0, 0.5)).add_tank((0, 0, 0), (1, 0, 1.2)).build("t")
    s = case.state
    right = (s.kind == ParticleKind.FIXED_BOUNDARY) & (s.position[:, 0] > 1) & (s.position[:, 2] > 0)
    position, ghost = s.position[right], s.ghost_offset[right] / dp
    depth_in = (position[:, 0] - 1) / dp                        # 0.5, 1.5, ...
    depth_down = (1.2 - position[:, 2]) / dp                    # 0.5 ..
    up = depth_down < depth_in - 1e-6
    np.testing.assert_allclose(ghost[up], np.c_[np.zeros(up.sum()), np.zeros(up.sum()), 2 * depth_down[up]],
                               atol=1e-9)
    inward = depth_in < depth_down - 1e-6
    np.testing.assert_allclose(ghost[inward, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(ghost[inward, 0], -2 * depth_in[inward], atol=1e-9)
    top_inner = np.argmin(np.abs(depth_in - 0.5) + np.abs(depth_down - 0.5))
    np.testing.assert_allclose(ghost[top_inner], [-1.0, 0.0, 1.0], atol=1e-9)
    layers = p.wall_layers
    assert up.sum() == layers * (layers - 1) // 2 and inward.sum() > 20     # the crest's rows: (L-1) + ... + 1


def test_a_3d_tanks_vertex_corners_are_plain_dbc_and_its_edges_and_faces_mirror():
    """Where three walls meet, ghost nodes mirrored through the vertex let
    corner fluid sink into the floor (measured on the Qiu rising-block tank);
    those particles keep plain DBC. Edges (two walls) and faces still mirror."""
    dp = 0.05
    p = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=20.0, wall_treatment="mdbc")
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, 0.5, 0.5)).add_tank((0, 0, 0), (0.5, 0.5, 0.6)).build("t")
    s = case.state
    wall = s.kind == ParticleKind.FIXED_BOUNDARY
    outside = np.count_nonzero((s.position < 0) | (s.position > [0.5, 0.5, 0.6]), axis=1)
    vertex, edge, face = (wall & (outside == n) for n in (3, 2, 1))
    layers = p.wall_layers
    assert vertex.sum() == 4 * layers ** 3           # the floor's four corners (the tank is open on top)
    np.testing.assert_array_equal(s.ghost_offset[vertex], 0.0)
    below_crest = s.position[:, 2] < 0.6 - 1.5 * layers * dp      # nearer the tank's inside than its crest
    assert np.all(np.count_nonzero(s.ghost_offset[edge & below_crest], axis=1) == 2)
    assert np.all(np.count_nonzero(s.ghost_offset[face & below_crest], axis=1) == 1)
    # by the crest, up through it (or through the crest's edge with the inside)
    assert np.all(s.ghost_offset[wall & ~below_crest & (s.position[:, 2] > 0), 2] >= 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_density_is_the_extrapolated_hydrostatic_density(dim):
    dp = 0.05
    p = SPHParameters(dim=dim, particle_spacing_m=dp, sound_speed_m_s=20.0, wall_treatment="mdbc")
    y = 0.5 if dim == 3 else 0.0
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, y, 0.5)).add_tank((0, 0, 0), (0.5, y, 0.6)).build("t")
    s = case.state
    s.density[s.kind != ParticleKind.FLUID] = 1000.0       # forget the builder's start
    cells = CellList.build(s.position, p.support_radius_m)
    apply_mdbc(s, cells, FluidRates(p).constants, dim)
    wall = s.kind != ParticleKind.FLUID
    floor = wall & (s.position[:, 2] < 0) & (s.position[:, 0] > 0.1) & (s.position[:, 0] < 0.4)
    if dim == 3:
        floor &= (s.position[:, 1] > 0.1) & (s.position[:, 1] < 0.4)
    # a layer deeper than the support below the surface (the 4th in 3D) reaches no fluid: rho0 at once
    deep = floor & (np.linalg.norm(s.ghost_offset, axis=1) >= 2 * p.support_radius_m)
    assert (dim == 3) == bool(deep.any())
    np.testing.assert_array_equal(s.density[deep], 1000.0)
    floor &= ~deep
    # the method's promise: the hydrostatic density at the ghost node, carried
    # linearly (with its gradient there) to the wall particle
    def rho(z):
        return density_from_pressure(1000 * 9.81 * (0.5 - z), 1000, p.tait_b_pa, 7)
    z = s.position[floor, 2]
    z_ghost = z + s.ghost_offset[floor, 2]
    slope = (rho(z_ghost + 1e-5) - rho(z_ghost - 1e-5)) / 2e-5
    expected = rho(z_ghost) + (z - z_ghost) * slope
    np.testing.assert_allclose(s.density[floor], expected, rtol=2e-4)
    # and the wall holds the water up: its pressure is near rho0 g (H - z)
    measured = pressure(s.density[floor], 1000, p.tait_b_pa, 7)
    np.testing.assert_allclose(measured, 1000 * 9.81 * (0.5 - z), atol=0.02 * 1000 * 9.81 * 0.5)


@pytest.mark.parametrize("wall, slip, gap_ok", [("dbc", "zero", False), ("mdbc", "zero", True),
                                                ("mdbc", "free_slip", True)])
def test_water_running_over_a_dry_floor_stays_on_it(wall, slip, gap_ok):
    """A dam-break tongue on a dry floor: plain DBC compresses the newly wetted
    wall particles and lifts the water off by more than a particle spacing
    (the DBC gap); mDBC keeps the first fluid layer at about dp / 2, with
    walls at rest or free-slip."""
    dp = 0.01
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=24.0, wall_treatment=wall,
                      wall_viscosity_factor=0.0, mdbc_slip=slip)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0, 0.3))
    case = builder.add_tank((0, 0, 0), (1.2, 0, 0.4)).build("tongue")
    simulation = Simulation(case)
    while simulation.time_s < 0.3:
        simulation.step()
    s = simulation.state
    downstream = s.fluid & (s.position[:, 0] > 0.5) & (s.position[:, 0] < 0.8)
    assert downstream.sum() > 20
    lowest = s.position[downstream, 2].min()
    if gap_ok:
        assert lowest < 0.8 * dp
    else:
        assert lowest > 1.2 * dp


def test_plain_dbc_cases_keep_no_ghost_nodes_and_mdbc_on_them_is_a_clear_error():
    """Ghost offsets (24 B per particle) exist only where mDBC reads them, and
    reference positions only where a group moves."""
    p = SPHParameters(dim=2, particle_spacing_m=0.1, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (1, 0, 1)).add_tank((0, 0, 0), (1, 0, 1.2)).build("t")
    assert case.state.ghost_offset.shape == (0, 3)
    assert case.state.reference_position.shape == (0, 3)
    case.state.permute(np.arange(case.state.count)[::-1])      # a re-sort leaves them empty
    assert case.state.ghost_offset.shape == (0, 3)
    cells = CellList.build(case.state.position, p.support_radius_m)
    mdbc = replace(p, wall_treatment="mdbc")
    with pytest.raises(ConfigError, match="ghost nodes"):
        apply_mdbc(case.state, cells, FluidRates(mdbc).constants, 2)


@pytest.mark.parametrize("dim", [2, 3])
def test_free_slip_walls_take_the_fluid_velocity_at_their_ghost_with_the_normal_part_reversed(dim):
    """Under a uniform flow the Shepard mean at a ghost node is that flow: the
    floor gets its horizontal part and minus its vertical part, a side wall
    minus its part across the wall; a wall with no fluid near its ghost rests,
    and with mdbc_slip='zero' every wall does."""
    dp = 0.05
    y = 0.5 if dim == 3 else 0.0
    flow = np.array([0.5, 0.2 if dim == 3 else 0.0, -0.3])
    for slip in ("free_slip", "zero"):
        p = SPHParameters(dim=dim, particle_spacing_m=dp, sound_speed_m_s=20.0, wall_treatment="mdbc", mdbc_slip=slip)
        case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, y, 0.5)).add_tank((0, 0, 0), (0.5, y, 1.0)).build("t")
        s = case.state
        s.velocity[s.fluid] = flow
        apply_mdbc(s, CellList.build(s.position, p.support_radius_m), FluidRates(p).constants, dim, p.mdbc_slip)
        wall = s.kind == ParticleKind.FIXED_BOUNDARY
        inside_y = (s.position[:, 1] > 0.1) & (s.position[:, 1] < 0.4) if dim == 3 else True
        floor = wall & (s.position[:, 2] < 0) & (s.position[:, 0] > 0.1) & (s.position[:, 0] < 0.4) & inside_y
        side = wall & (s.position[:, 0] < 0) & (s.position[:, 2] > 0.1) & (s.position[:, 2] < 0.4) & inside_y
        dry = wall & (s.position[:, 2] > 0.5 + 2 * p.support_radius_m)
        # and a layer deeper than the support below the surface, which reaches no fluid (3D)
        dry |= wall & (np.linalg.norm(s.ghost_offset, axis=1) >= 2 * p.support_radius_m)
        floor &= ~dry
        side &= ~dry
        assert floor.sum() > 5 and side.sum() > 5 and dry.sum() > 5
        if slip == "zero":
            np.testing.assert_array_equal(s.velocity[wall], 0.0)
            continue
        tolerance = 1e-6          # the stored single-precision velocity
        np.testing.assert_allclose(s.velocity[floor], np.broadcast_to(flow * [1, 1, -1], (floor.sum(), 3)),
                                   atol=tolerance)
        np.testing.assert_allclose(s.velocity[side], np.broadcast_to(flow * [-1, 1, 1], (side.sum(), 3)),
                                   atol=tolerance)
        np.testing.assert_array_equal(s.velocity[dry], 0.0)


def test_a_bad_slip_name_is_a_clear_error():
    with pytest.raises(ConfigError, match="mdbc_slip must be one of"):
        SPHParameters(dim=2, particle_spacing_m=0.1, sound_speed_m_s=20.0, wall_treatment="mdbc", mdbc_slip="slip")


def test_a_body_touching_a_free_slip_wall_feels_it_at_rest_and_the_fluid_feels_its_slip_velocity():
    """Free-slip mDBC gives a fixed wall particle the fluid's mirrored velocity
    for the fluid's sake; a body's DBC contact with that wall reads the wall's
    own velocity, zero. So a body resting on the floor is not dragged along by
    the water flowing past it, and free slip runs in cases with bodies."""
    dp = 0.01
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0, wall_treatment="mdbc",
                      mdbc_slip="free_slip")
    floor = [(i * dp, 0.0, -k * dp) for i in range(-4, 5) for k in range(3)]
    body = [(i * dp, 0.0, 0.9 * dp) for i in range(-1, 2)]
    fluid = [(3 * dp, 0.0, dp)]
    kind = [ParticleKind.FIXED_BOUNDARY] * len(floor) + [ParticleKind.BODY_BOUNDARY] * len(body) + [ParticleKind.FLUID]
    group = [-1] * len(floor) + [0] * len(body) + [-1]
    velocity = np.zeros((len(kind), 3))
    velocity[len(floor):len(floor) + len(body)] = (0.05, 0.0, -0.02)          # sliding onto the floor
    velocity[-1] = (0.3, 0.0, 0.0)
    state = ParticleState.from_arrays(floor + body + fluid, velocity, 1001.0, p.particle_mass_kg, kind, group)
    cells = CellList.build(state.position, p.support_radius_m, state.kind)
    rates = FluidRates(p)

    def contact_and_fluid(wall_velocity):
        state.velocity[:len(floor)] = wall_velocity
        r = rates(state, cells)
        return r.contact_acceleration[len(floor):len(floor) + len(body)].copy(), r.acceleration[-1].copy()

    contact_at_rest, fluid_at_rest = contact_and_fluid((0.0, 0.0, 0.0))
    contact_slip, fluid_slip = contact_and_fluid((0.3, 0.0, 0.0))         # what free slip would set
    assert np.abs(contact_at_rest).max() > 0                                # the body does touch the floor
    np.testing.assert_array_equal(contact_slip, contact_at_rest)
    assert not np.allclose(fluid_slip, fluid_at_rest)                      # fluid pairs read the slip velocity
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.2)).add_tank((0, 0, 0), (0.4, 0, 0.4))
    builder.add_body("box", box_prism(0.08, 0.04, (0.2, 0.0, 0.3)), density_kg_m3=500.0)
    Simulation(builder.build("floating"))                                  # no longer refused


def test_free_slip_walls_take_the_ringing_out_of_the_first_wall_impact():
    """Lobovsky's dam break at dp = 10 mm (20 s for both runs): with walls at
    rest the sensor-2 gauge rings when the surge first hits the wall (measured
    peak 5.0 rho g H at t* = 2.50); with free-slip walls the fluid meets the
    wall's resistance on its way in (2.6 at t* = 2.66, the experiment's band
    ending at 2.6). A wall that did nothing new would leave the two alike."""
    from fsi.validation.lobovsky2d import Lobovsky2D
    metrics = {slip: Lobovsky2D(mdbc_slip=slip).run(dp=0.01).metrics for slip in ("free_slip", "zero")}
    assert all(2.4 < m["peak_time"] < 2.8 for m in metrics.values())     # both reached the wall in time
    assert metrics["free_slip"]["peak_pressure"] < 0.6 * metrics["zero"]["peak_pressure"]


def _paddle_holding_deep_water(wet_faces, no_penetration=True):
    """A 3-layer paddle block at x < 0 holding 1 m of water on its +x side, air behind it."""
    dp = 0.02
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=32.0, wall_treatment="mdbc",
                      mdbc_no_penetration=no_penetration)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0, 1.0))
    builder.add_tank((-0.2, 0, 0), (0.3, 0, 1.2))
    builder.add_boundary_block((-3 * dp, 0, 0), (0, 0, 1.2), wet_faces=wet_faces)
    return Simulation(builder.build("paddle"))


def test_a_thin_block_wet_on_one_side_holds_the_water_when_its_wet_face_is_named():
    """Each ghost node mirrors through the nearest face: without wet_faces the
    paddle's back layers mirror into the air behind it, carry no pressure and
    the water gets in (measured: a particle past the face at 0.22 s, near the
    floor) unless the no-penetration correction stops it; with
    wet_faces=("+x",) every layer mirrors into the water and none gets in."""
    def first_leak(simulation, until_s=0.3):
        while simulation.time_s < until_s:
            simulation.step()
            if np.any(simulation.state.position[simulation.state.fluid, 0] < -0.005):
                return simulation.time_s
        return None
    named = _paddle_holding_deep_water(("+x",))
    paddle = named.state.kind == ParticleKind.FIXED_BOUNDARY
    x, z = named.state.position[:, 0], named.state.position[:, 2]
    in_block = paddle & (x < 0) & (x > -0.06) & (z > 0.05)           # the paddle, not the floor under it
    assert np.all(named.state.ghost_offset[in_block, 0] > 0)          # every layer mirrors towards +x
    assert first_leak(named) is None
    assert first_leak(_paddle_holding_deep_water(("+x",), no_penetration=False)) is None
    assert first_leak(_paddle_holding_deep_water(None, no_penetration=False)) is not None
    assert first_leak(_paddle_holding_deep_water(None)) is None


def test_a_wet_face_that_is_not_a_face_is_refused():
    builder = CaseBuilder(SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0, wall_treatment="mdbc"))
    with pytest.raises(ConfigError, match="wet_faces names faces of the block among"):
        builder.add_boundary_block((0, 0, 0), (0.06, 0, 0.5), wet_faces=("+y",))


def test_still_water_stays_out_of_mdbc_walls_two_layers_deep_and_sinks_into_one():
    """hydrostatic2d at dp 0.05 m for 2 s with the tank's walls two layers
    deep holds (DBC needs three in 2D); one layer lets the water sink in
    (measured: 42 particles below or beside the tank by 2 s), which is why
    SPHParameters warns below two (mdbc_wall_layers)."""
    from fsi.config import ThinWallWarning
    from fsi.validation import get_case
    two = get_case("hydrostatic2d", wall_treatment="mdbc", wall_layer_count=2).run(dp=0.05, end_time_s=2.0)
    assert two.metrics["leaked"] == 0
    assert two.metrics["pressure_error"] < 0.02
    with pytest.warns(ThinWallWarning, match="still water settled past their surface"):
        one = get_case("hydrostatic2d", wall_treatment="mdbc", wall_layer_count=1).run(dp=0.05, end_time_s=2.0)
    assert one.metrics["leaked"] > 0
