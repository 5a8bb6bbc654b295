"""Case building: lattices, wall layers, hydrostatic start, clear errors."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, SPHParameters, ThinWallWarning
from fsi.sph.particles import SINGLE_ROUNDOFF, ParticleKind
from fsi.sph.terms.eos import pressure


@pytest.mark.parametrize("dim, expected_layers", [(2, 3), (3, 4)])
def test_walls_are_as_thick_as_the_kernel_support(dim, expected_layers):
    p = SPHParameters(dim=dim, particle_spacing_m=0.05, sound_speed_m_s=20.0)
    assert p.wall_layers == expected_layers
    y = 0.5 if dim == 3 else 0.0
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, y, 0.5)).add_tank((0, 0, 0), (1.0, y, 0.6)).build("t")
    wall = case.state.position[case.state.kind == ParticleKind.FIXED_BOUNDARY]
    assert wall[:, 2].min() == pytest.approx(-(expected_layers - 0.5) * 0.05)
    assert wall[:, 0].min() == pytest.approx(-(expected_layers - 0.5) * 0.05)
    fluid = case.state.position[case.state.fluid]
    assert fluid[:, 0].min() == pytest.approx(0.025) and fluid[:, 2].max() == pytest.approx(0.475)
    assert case.fluid_count == (10 * 10 * (10 if dim == 3 else 1))



@pytest.mark.parametrize("dim, layers", [(2, 2), (3, 3)])
def test_a_wall_layer_count_lays_that_many_layers_in_tanks_and_the_guard_reads_them(dim, layers):
    p = SPHParameters(dim=dim, particle_spacing_m=0.05, sound_speed_m_s=20.0, wall_treatment="mdbc",
                      wall_layer_count=layers)
    assert p.wall_layers == layers and p.full_support_wall_layers == layers + 1
    y = 0.5 if dim == 3 else 0.0
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, y, 0.5)).add_tank((0, 0, 0), (1.0, y, 0.6)).build("t")
    wall = case.state.position[case.state.kind == ParticleKind.FIXED_BOUNDARY]
    assert wall[:, 2].min() == pytest.approx(-(layers - 0.5) * 0.05)
    assert wall[:, 0].max() == pytest.approx(1.0 + (layers - 0.5) * 0.05)
    assert case.containers[0].wall_thickness_m == pytest.approx(layers * 0.05)


@pytest.mark.parametrize("count", [0, -1, 1.5, True, "2"])
def test_a_wall_layer_count_that_is_not_a_positive_whole_number_is_refused(count):
    with pytest.raises(ConfigError, match="wall_layer_count must be a whole number of layers"):
        SPHParameters(dim=3, particle_spacing_m=0.05, sound_speed_m_s=20.0, wall_layer_count=count)


@pytest.mark.parametrize("dim, mdbc_layers", [(2, 2), (3, 3)])
def test_walls_thinner_than_the_support_warn_under_dbc_and_thinner_than_one_layer_less_under_mdbc(dim, mdbc_layers):
    def parameters(**changes):
        return SPHParameters(dim=dim, particle_spacing_m=0.05, sound_speed_m_s=20.0, **changes)
    assert parameters().mdbc_wall_layers == mdbc_layers == parameters().full_support_wall_layers - 1
    with pytest.warns(ThinWallWarning, match="DBC walls need the full support"):
        parameters(wall_layer_count=mdbc_layers)
    with pytest.warns(ThinWallWarning, match=f"fewer layers than a fluid particle's support reaches \\({mdbc_layers}\\)"):
        parameters(wall_treatment="mdbc", wall_layer_count=mdbc_layers - 1)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parameters(wall_treatment="mdbc", wall_layer_count=mdbc_layers)
        parameters(wall_layer_count=mdbc_layers + 1)

def test_hydrostatic_start_matches_rho0_g_depth():
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.4)).add_tank((0, 0, 0), (1.0, 0, 0.6)).build("t")
    s = case.state
    expected = 1000 * 9.81 * (0.4 - s.position[:, 2])
    p_initial = pressure(s.density, 1000, p.tait_b_pa, 7)
    # the density is stored in single precision: dp = c0^2 drho, drho up to rho times the round-off
    stored = p.sound_speed_m_s ** 2 * 1000 * 1.01 * SINGLE_ROUNDOFF
    np.testing.assert_allclose(p_initial[s.fluid], expected[s.fluid], rtol=1e-9, atol=stored)
    # the floor under the water holds it up; the dry floor far away starts at rest density
    floor = (s.kind == ParticleKind.FIXED_BOUNDARY) & (s.position[:, 2] < 0)
    under = floor & (s.position[:, 0] < 0.4)
    dry = floor & (s.position[:, 0] > 0.6)
    np.testing.assert_allclose(p_initial[under], expected[under], rtol=1e-9, atol=stored)
    np.testing.assert_allclose(s.density[dry], 1000.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_box_of_any_size_holds_the_particles_that_fit(dim):
    """A tank 1.0 m and a block from 0.45 m at dp = 0.03 m (33.3 and 18.3
    dp): 33 cells fill the tank from its corner and its upper walls stand on
    0.99 m; the block's 18 cells would reach 0.99 m, so its last column,
    centred dp/2 from that face, stays (exactly one dp from the first wall
    particle) and nothing lies in a wall; the case reports what it holds."""
    dp = 0.03
    p = SPHParameters(dim=dim, particle_spacing_m=dp, sound_speed_m_s=20.0)
    y = 0.5 if dim == 3 else 0.0
    case = (CaseBuilder(p).add_fluid_block((0.45, 0, 0), (1.0, y, 0.5))
            .add_tank((0, 0, 0), (1.0, y, 1.0)).build("t"))
    s = case.state
    fluid, wall = s.position[s.fluid], s.position[s.kind == ParticleKind.FIXED_BOUNDARY]
    assert fluid[:, 0].max() == pytest.approx(0.975)
    side = (wall[:, 2] > 0) & ((wall[:, 1] > 0) & (wall[:, 1] < 0.48) if dim == 3 else True)   # not floor, not y walls
    right_wall = wall[side & (wall[:, 0] > 0.9), 0]
    assert right_wall.min() == pytest.approx(1.005)
    columns = 16 if dim == 3 else 1                     # 0.5 m across: 16 cells, 0.48 m
    assert case.fluid_count == 18 * 16 * columns
    block = case.fluid_blocks[0]
    asked = 0.55 * 0.5 * (0.5 if dim == 3 else 1.0)
    assert block.volume_m3(dim, filled=False) == pytest.approx(asked)
    filled = 0.54 * 0.48 * (0.48 if dim == 3 else 1.0)
    assert block.volume_m3(dim) == pytest.approx(filled)
    assert case.fluid_volume_m3 == pytest.approx(filled, rel=1e-6)
    assert case.fluid_mass_kg == pytest.approx(1000.0 * filled, rel=1e-6)
    np.testing.assert_allclose(case.containers[0].inner_upper_m[[0, 2]], [0.99, 0.99])


def test_a_block_sharing_a_tank_face_off_its_lattice_leaves_the_wall_free():
    """A block from 0.46 m to the tank's 1.0 m at dp = 0.03 m: its 18 cells
    (0.475 + k dp) would put a column at 0.985 m, 0.015 m from the first
    column of the tank's walls (1.005 m, outside the filled face at 0.99 m):
    that column is left out, the next one (0.955 m) stays."""
    p = SPHParameters(dim=2, particle_spacing_m=0.03, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0.46, 0, 0), (1.0, 0, 0.3)).add_tank((0, 0, 0), (1.0, 0, 0.6)).build("t")
    fluid = case.state.position[case.state.fluid]
    assert fluid[:, 0].max() == pytest.approx(0.955)
    assert case.fluid_blocks[0].particles == 18 * 10
    assert case.fluid_count == 17 * 10


def test_bad_geometry_is_a_clear_error():
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    with pytest.raises(ConfigError, match="thinner than dp"):
        CaseBuilder(p).add_fluid_block((0, 0, 0), (0.019, 0, 0.4))
    with pytest.raises(ConfigError, match="not a finite number"):
        CaseBuilder(p).add_fluid_block((0, 0, 0), (float("nan"), 0, 0.4))
    with pytest.raises(ConfigError, match="thinner than dp"):
        CaseBuilder(p).add_fluid_block((0, 0, 0), (0.0, 0, 0.4))
    with pytest.raises(ConfigError, match="no fluid"):
        CaseBuilder(p).add_tank((0, 0, 0), (1, 0, 1)).build("empty")


def test_bad_parameters_are_clear_errors():
    with pytest.raises(ConfigError, match="dim must be 2 or 3"):
        SPHParameters(dim=4, particle_spacing_m=0.1, sound_speed_m_s=10)
    with pytest.raises(ConfigError, match="particle_spacing_m must be positive"):
        SPHParameters(dim=2, particle_spacing_m=-0.1, sound_speed_m_s=10)
    with pytest.raises(ConfigError, match="x-z plane"):
        SPHParameters(dim=2, particle_spacing_m=0.1, sound_speed_m_s=10, gravity_m_s2=(0, -9.81, 0))
    with pytest.raises(ValueError):
        SPHParameters(dim=2, particle_spacing_m=0.1, sound_speed_m_s=10, kernel="quintic")


def test_a_boundary_block_off_the_lattice_mirrors_its_ghost_nodes_through_its_filled_faces():
    """A block 0.1 m wide at dp = 0.03 m holds 3 columns (0.015, 0.045,
    0.075 m): its filled face is at 0.09 m, and the column next to it
    mirrors through that face (mDBC ghost offset +0.03 m), not through 0.1 m."""
    p = SPHParameters(dim=2, particle_spacing_m=0.03, sound_speed_m_s=20.0, wall_treatment="mdbc")
    builder = CaseBuilder(p).add_fluid_block((0.2, 0, 0), (0.5, 0, 0.3)).add_tank((0, 0, 0), (0.6, 0, 0.6))
    builder.add_boundary_block((0.3, 0, 0.4), (0.4, 0, 0.49))
    s = builder.build("t").state
    block = (s.kind == ParticleKind.FIXED_BOUNDARY) & (s.position[:, 2] > 0.4) & (s.position[:, 0] > 0.3) \
        & (s.position[:, 0] < 0.5)
    x = s.position[block, 0]
    np.testing.assert_allclose(np.unique(np.round(x, 6)), [0.315, 0.345, 0.375])
    last = block & np.isclose(s.position[:, 0], 0.375) & np.isclose(s.position[:, 2], 0.445)
    np.testing.assert_allclose(s.ghost_offset[last][0], [0.03, 0.0, 0.0], atol=1e-12)
