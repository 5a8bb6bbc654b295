"""ParticleState reordering: a re-sort by cell moves every row in place, and
whatever indexes rows (the coupling's body members) notices."""
import numpy as np

from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.build.geometry import box_prism
from fsi.sph.particles import FIELD_DTYPES, ParticleKind, ParticleState
from fsi.system import Simulation


def random_state(count=500, seed=0):
    rng = np.random.default_rng(seed)
    return ParticleState.from_arrays(rng.normal(size=(count, 3)), rng.normal(size=(count, 3)),
                                     1000 + rng.normal(size=count), 0.5, rng.integers(0, 4, count),
                                     rng.integers(-1, 3, count), ghost_offset=rng.normal(size=(count, 3)))


def test_positions_stay_double_and_velocity_and_density_single_through_steps_filters_and_re_sorts():
    """DualSPHysics's precision: a path that upcast an array would cost its
    memory twice and compile every kernel again for the other type."""
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0, shepard_every_steps=3)
    simulation = Simulation(CaseBuilder(p).add_fluid_block((0, 0, 0), (0.2, 0, 0.2))
                            .add_tank((0, 0, 0), (0.4, 0, 0.3)).build("column"))
    simulation.reorder_every_steps = 2
    for _ in range(7):
        simulation.step()
    for name, array in simulation.state._arrays():
        assert array.dtype == FIELD_DTYPES[name], name
    assert simulation.state.velocity.dtype == np.float32 and simulation.state.position.dtype == np.float64


def test_a_full_permutation_moves_every_row_in_place_of_the_same_arrays():
    state = random_state()
    before = state.copy()
    arrays = {name: array for name, array in state._arrays()}
    order = np.random.default_rng(1).permutation(state.count).astype(np.int32)
    state.permute(order)
    for name, array in before._arrays():
        np.testing.assert_array_equal(getattr(state, name), array[order], err_msg=name)
        # no second copy of the largest array at a re-sort
        assert getattr(state, name) is arrays[name], name
    assert state.row_revision == 1


def test_keeping_rows_drops_the_others_and_counts_as_a_reordering():
    state = random_state()
    before = state.copy()
    mask = before.density > 1000
    state.keep(mask)
    for name, array in before._arrays():
        np.testing.assert_array_equal(getattr(state, name), array[mask], err_msg=name)
    assert state.row_revision == 1


def test_the_coupling_finds_a_bodys_particles_again_after_a_re_sort():
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.3)).add_tank((0, 0, 0), (0.8, 0, 0.5))
    builder.add_body("box", box_prism(0.1, 0.06, (0.6, 0, 0.2)), density_kg_m3=500.0)
    simulation = Simulation(builder.build("box"))
    simulation.step()                                    # step 0 re-sorts by cell
    state = simulation.state
    state.permute(np.random.default_rng(2).permutation(state.count))
    members = simulation.coupling._group_members(state)[(int(ParticleKind.BODY_BOUNDARY), 0)]
    np.testing.assert_array_equal(members, np.flatnonzero(state.kind == ParticleKind.BODY_BOUNDARY))
