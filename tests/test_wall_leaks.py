"""mDBC walls in 3D: ghost nodes where the water is, the no-penetration
correction, and no fluid inside a wall or a block (fsi.build.ghosts,
fsi.sph.terms.no_penetration, fsi.sph.guards)."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters, ThinWallWarning
from fsi.sph.guards import fluid_inside_walls
from fsi.sph.neighbors import CellList
from fsi.sph.particles import ParticleKind
from fsi.sph.rates import FluidRates
from fsi.sph.terms.mdbc import apply_mdbc
from fsi.sph.integrators import VerletIntegrator
from fsi.validation.dambreak_box3d import DamBreakBox3D


def _tank_with_block(dp=0.05, **scheme):
    p = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=20.0, wall_treatment="mdbc", **scheme)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0.6, 0.3)).add_tank((0, 0, 0), (1.0, 0.6, 0.5))
    builder.add_boundary_block((0.5, 0.2, 0.0), (0.7, 0.4, 0.4), name="block")
    return builder.build("block on floor")


def test_a_block_on_the_floor_mirrors_into_the_water_and_the_floor_under_it_keeps_plain_dbc():
    """Mirrored through the block's lower face, its bottom rows' ghost nodes
    would lie in the floor, read no fluid and keep rho0 beside the face that
    takes the impact; they mirror through a side face instead."""
    case = _tank_with_block()
    s = case.state
    block = np.isin(np.arange(s.count), case.structures["block"])
    ghosts = s.position[block] + s.ghost_offset[block]
    assert np.all(np.any(s.ghost_offset[block] != 0.0, axis=1))        # every particle of the block mirrors
    assert np.all(ghosts[:, 2] > 0.0)                                   # none into the floor
    inside = np.all((ghosts > [0.5, 0.2, 0.0]) & (ghosts < [0.7, 0.4, 0.4]), axis=1)
    assert not inside.any()
    floor = (~block) & (s.kind == ParticleKind.FIXED_BOUNDARY) & (s.position[:, 2] < 0)
    under = floor & np.all((s.position[:, :2] > [0.5, 0.2]) & (s.position[:, :2] < [0.7, 0.4]), axis=1)
    assert under.any()
    np.testing.assert_array_equal(s.ghost_offset[under & (s.position[:, 2] > -0.05)], 0.0)


def test_fluid_inside_a_fixed_block_is_found_as_leaked():
    case = _tank_with_block()
    s = case.state
    assert len(fluid_inside_walls(s, case.containers, 0.05, 3)) == 0
    fluid = np.flatnonzero(s.kind == ParticleKind.FLUID)[:2]
    s.position[fluid[0]] = (0.6, 0.3, 0.2)                             # deep in the block
    s.position[fluid[1]] = (0.49, 0.3, 0.2)                            # beside its face: not a leak
    assert set(fluid_inside_walls(s, case.containers, 0.05, 3)) == {s.identity[fluid[0]]}


def _one_particle_over_the_floor(height_dp, vertical_speed, no_penetration=True):
    """A fluid block resting on a tank's floor, its first layer lowered to
    height_dp over the wall's first layer and moving at vertical_speed."""
    dp = 0.05
    p = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=20.0, wall_treatment="mdbc",
                      mdbc_no_penetration=no_penetration, gravity_m_s2=(0.0, 0.0, 0.0))
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, 0.5, 0.3)).add_tank((0, 0, 0), (0.5, 0.5, 0.4)).build("t")
    s = case.state
    a = int(np.flatnonzero((s.kind == ParticleKind.FLUID) & (np.abs(s.position[:, 0] - 0.225) < 1e-9)
                           & (np.abs(s.position[:, 1] - 0.225) < 1e-9) & (s.position[:, 2] < dp))[0])
    s.position[a, 2] = -0.5 * dp + height_dp * dp
    s.velocity[a] = (0.3, 0.0, vertical_speed)
    s.velocity_previous[a] = s.velocity[a]
    cells = CellList.build(s.position, p.support_radius_m)
    rates = FluidRates(p)
    apply_mdbc(s, cells, rates.constants, 3, p.mdbc_slip)
    return s, a, rates(s, cells), p


@pytest.mark.parametrize("height_dp, factor", [(0.1, 1.0), (0.25, 1.0), (0.375, 0.5), (0.5, 0.0), (1.0, 0.0)])
def test_the_correction_ramps_from_nothing_on_the_wall_surface_to_all_a_quarter_dp_inside(height_dp, factor):
    s, a, rates, _ = _one_particle_over_the_floor(height_dp, -1.0)
    row = rates.no_penetration[a]
    assert row[3] == pytest.approx(factor, abs=1e-6)
    if factor:
        np.testing.assert_allclose(row[:3], (0.0, 0.0, factor), atol=1e-6)  # out of the floor: z only
        np.testing.assert_allclose(row[4:], 0.0)                          # a fixed wall does not move


def test_the_integrator_stops_the_motion_into_the_wall_and_keeps_the_rest():
    s, a, rates, p = _one_particle_over_the_floor(0.2, -1.0)
    z0 = float(s.position[a, 2])
    VerletIntegrator(p).advance(s, rates, 0.0, 1e-3, None)
    assert s.velocity[a, 2] >= 0.0                            # no longer into the floor
    assert s.velocity[a, 0] == pytest.approx(0.3, abs=0.05)    # sliding along it goes on
    assert s.position[a, 2] >= z0 - 1e-9                      # not a step further in
    off, b, rates_off, _ = _one_particle_over_the_floor(0.2, -1.0, no_penetration=False)
    assert len(rates_off.no_penetration) == 0
    VerletIntegrator(p).advance(off, rates_off, 0.0, 1e-3, None)
    assert off.position[b, 2] < z0                            # without it, it goes on into the floor


def test_a_particle_leaving_the_wall_keeps_its_motion():
    s, a, rates, p = _one_particle_over_the_floor(0.2, +1.0)
    assert rates.no_penetration[a, 3] == 1.0                  # the row is geometric
    z0 = float(s.position[a, 2])
    VerletIntegrator(p).advance(s, rates, 0.0, 1e-3, None)
    assert float(s.position[a, 2]) - z0 == pytest.approx(1e-3, rel=0.2)


@pytest.mark.parametrize("slip", ["free_slip", "no_slip"])
def test_a_3d_dam_break_against_a_box_leaks_nothing_through_mdbc_walls(slip):
    """CaseDambreak's geometry at dp 0.05 m through the impact on the box
    and the flow along the floor to the far wall: no fluid inside the
    tank's walls or the box, none out of the domain."""
    record = DamBreakBox3D(wall_treatment="mdbc", mdbc_slip=slip).run(dp=0.05, end_time_s=0.6)
    assert record.leaked_fluid == 0
    assert record.removed_fluid == 0


def test_without_the_no_penetration_correction_the_same_run_leaks():
    """The control of the test above (measured: a particle inside the box at
    0.37 s, five in the floor by 0.6 s)."""
    record = DamBreakBox3D(wall_treatment="mdbc", mdbc_slip="free_slip", mdbc_no_penetration=False).run(
        dp=0.05, end_time_s=0.6)
    assert record.leaked_fluid > 0


def test_mdbc_walls_two_layers_deep_keep_the_same_dam_break_out():
    """The tank's walls two layers deep (DBC needs four), free slip (the
    slip mode that leaked): the impact on the box, the run-up on the far
    wall and the wave back, 1.5 s, nothing inside a wall or out of the
    domain (no slip too, and both at dp 0.017 and 0.03 m: docs/validation.md)."""
    with pytest.warns(ThinWallWarning, match="still water settled past their surface"):   # a 3D tank takes 3
        record = DamBreakBox3D(wall_treatment="mdbc", mdbc_slip="free_slip", wall_layer_count=2).run(
            dp=0.05, end_time_s=1.5)
    assert record.leaked_fluid == 0
    assert record.removed_fluid == 0


def test_dbc_walls_two_layers_deep_let_the_same_dam_break_through():
    """The control of the test above (measured: 3 fluid particles inside
    the walls by 1.5 s; one layer, 13 by 0.6 s)."""
    with pytest.warns(ThinWallWarning, match="DBC walls need the full support"):
        record = DamBreakBox3D(wall_layer_count=2).run(dp=0.05, end_time_s=1.5)
    assert record.leaked_fluid > 0


class _Seen:
    """What the crest recorder reads of a simulation: its state and time."""

    def __init__(self, state):
        self.state, self.time_s = state, 0.0
        self.leaked_identities: set[int] = set()


def test_fluid_removed_after_crossing_the_crest_is_overtopping_and_any_other_escaped():
    """dambreak_box3d tells water that spilled over the walls' crest (and
    then left the domain outside the tank) from fluid lost any other way."""
    from fsi.validation.dambreak_box3d import CrestRecorder
    from fsi.sph.particles import ParticleState
    tank = np.array([1.6, 0.67, 0.4])
    dp = 0.05
    # three fluid particles: inside the tank, on the far wall's crest, inside the tank again
    position = np.array([[0.5, 0.3, 0.1], [1.65, 0.3, 0.41], [0.8, 0.3, 0.1]])
    state = ParticleState.from_arrays(position, np.zeros((3, 3)), 1000.0, 1.0, ParticleKind.FLUID)
    recorder = CrestRecorder(lambda simulation: {}, interval_s=0.01, tank_m=tank, dp=dp)
    recorder(_Seen(state))
    assert recorder.removed_over_crest() == 0
    # the one on the crest and the second one inside go (both out of the domain)
    state.keep(np.array([True, False, False]))
    recorder(_Seen(state))
    assert recorder.removed_over_crest() == 1
    restored = CrestRecorder(lambda simulation: {}, interval_s=0.01, tank_m=tank, dp=dp)
    restored.restore_state(recorder.checkpoint_state())
    assert restored.removed_over_crest() == 1


def test_water_found_in_a_wall_after_it_overtopped_is_told_from_a_leak():
    """Water over the crest that runs down a wall's outside and is pressed
    into it is overtopped_into_walls; fluid found in a wall from inside
    the tank is leaked."""
    from fsi.validation.dambreak_box3d import CrestRecorder
    from fsi.sph.particles import ParticleState
    tank = np.array([1.6, 0.67, 0.4])
    position = np.array([[0.5, 0.3, 0.1], [1.65, 0.3, 0.41], [0.8, 0.3, 0.1]])
    state = ParticleState.from_arrays(position, np.zeros((3, 3)), 1000.0, 1.0, ParticleKind.FLUID)
    seen = _Seen(state)
    recorder = CrestRecorder(lambda simulation: {}, interval_s=0.01, tank_m=tank, dp=0.05)
    recorder(seen)
    over, inside = int(state.identity[1]), int(state.identity[2])
    state.position[1] = (1.66, 0.3, 0.3)                     # down the far wall's outside, into it
    state.position[2] = (-0.04, 0.3, 0.1)                    # into the near wall from the tank
    seen.leaked_identities = {over, inside}
    recorder(seen)
    assert recorder.leaked_after_overtopping == {over}
    restored = CrestRecorder(lambda simulation: {}, interval_s=0.01, tank_m=tank, dp=0.05)
    restored.restore_state(recorder.checkpoint_state())
    assert restored.leaked_after_overtopping == {over} and restored.leaked == {over, inside}
