"""The cell list finds exactly the pairs a brute-force search finds."""
import numpy as np
import pytest

from fsi.sph.neighbors import (CellList, GridStorage, clipped_row_range,
                               neighbour_lists, offset_in_cell, row_range)
from oracles import brute_force_neighbour_lists


@pytest.mark.parametrize("reach", [1, 2, 3])
@pytest.mark.parametrize("dim", [2, 3])
def test_cell_list_equals_brute_force(dim, reach):
    rng = np.random.default_rng(3)
    n = 800 if dim == 2 else 1500
    position = rng.uniform(0, 1, size=(n, 3)) * np.array([1.0, 0.7, 0.4])
    if dim == 2:
        position[:, 1] = 0
    radius = 0.09
    found = neighbour_lists(position, radius, reach)
    expected = brute_force_neighbour_lists(position, radius)
    assert sum(len(x) for x in expected) > 10 * n      # a real test: many pairs
    for a in range(n):
        np.testing.assert_array_equal(found[a], expected[a])


# the candidates kept, as a fraction of whole rows', geometry alone: 2D rows
# of 3 cells of 2h lose little, the 3D loop's cells of h a third, the pair
# list's wider radius on 2D cells of 2h almost half
@pytest.mark.parametrize("dim, reach, radius_in_supports, kept_at_most",
                         [(2, 1, 1.0, 0.95), (2, 2, 1.1, 0.65), (3, 2, 1.0, 0.75), (3, 3, 1.1, 0.5)])
def test_a_row_cut_to_the_sphere_keeps_every_particle_within_the_radius_and_fewer_candidates(
        dim, reach, radius_in_supports, kept_at_most):
    """clipped_row_range against whole rows of cells: the pair loops (support
    on cells of support / reach) and the pair list (support + skin) lose no
    neighbour to the cut, from points inside the grid and off it (mDBC's
    ghost nodes)."""
    rng = np.random.default_rng(8)
    extent = np.array([1.0, 0.7 if dim == 3 else 0.0, 0.4])
    position = rng.uniform(0, 1, size=(3000, 3)) * extent
    support = 0.09
    cells = CellList.build(position, support, reach=reach)
    radius = radius_in_supports * support
    search = int(np.ceil(radius / cells.cell_size - 1e-9))
    inverse = 1.0 / cells.cell_size
    points = np.concatenate([position[:150], rng.uniform(-0.05, 1.05, size=(50, 3)) * extent])
    whole = cut = 0
    for point in points:
        ijk = np.clip(np.floor((point - cells.origin) * inverse).astype(int), 0, cells.shape - 1)
        cell = int(ijk[0] + cells.shape[0] * (ijk[1] + cells.shape[1] * ijk[2]))
        offset = offset_in_cell(*point, cells.origin, inverse, cells.shape, cell)
        for dz in range(-search, search + 1):
            for dy in range(-search, search + 1):
                start, end = row_range(cells.cell_start, cells.shape, cell, dy, dz, search)
                first, stop = clipped_row_range(cells.cell_start, cells.shape, cell, *offset, dy, dz, search,
                                                radius * inverse)
                row = cells.order[start:end]
                near = row[np.sum((position[row] - point) ** 2, axis=1) < radius ** 2]
                if stop > first:
                    assert start <= first and stop <= end
                assert set(near) <= set(cells.order[first:stop])
                whole += end - start
                cut += max(stop - first, 0)
    assert cut < kept_at_most * whole


@pytest.mark.parametrize("dim, reach", [(2, 1), (3, 1), (3, 2)])
def test_a_cell_is_wet_where_a_cell_within_reach_holds_fluid(dim, reach):
    """CellList.wet, the mark the pair loops skip dry walls by, against each
    cell's own block of neighbouring cells."""
    rng = np.random.default_rng(9)
    position = rng.uniform(0, 1, size=(4000, 3)) * np.array([1.0, 0.6 if dim == 3 else 0.0, 0.5])
    kind = np.where(position[:, 0] + 0.5 * position[:, 2] < 0.45, 0, 1).astype(np.int8)    # fluid in one corner
    cells = CellList.build(position, 0.08, kind, reach=reach)
    holds_fluid = (cells.fluid_count > 0).reshape(cells.shape[::-1])          # (z, y, x)
    expected = np.zeros_like(holds_fluid)
    nz, ny, nx = holds_fluid.shape
    for iz, iy, ix in np.ndindex(*holds_fluid.shape):
        expected[iz, iy, ix] = holds_fluid[max(iz - reach, 0):iz + reach + 1, max(iy - reach, 0):iy + reach + 1,
                                           max(ix - reach, 0):ix + reach + 1].any()
    np.testing.assert_array_equal(cells.wet, expected.ravel())
    assert 0.2 < expected.mean() < 0.8               # both wet and dry cells


def test_cell_list_is_a_permutation_grouped_by_cell():
    rng = np.random.default_rng(4)
    position = rng.uniform(-3, 5, size=(500, 3))
    cells = CellList.build(position, 0.7)
    assert sorted(cells.order.tolist()) == list(range(500))
    assert np.all(np.diff(cells.cell_of[cells.order]) >= 0)
    assert cells.cell_start[-1] == 500


def test_a_grid_rebuilt_into_kept_arrays_equals_a_fresh_one_and_allocates_only_to_grow():
    """The step rebuilds its grid into the arrays of the last one (no
    allocation in the step), whatever the particles did in between."""
    rng = np.random.default_rng(6)
    kind = rng.integers(0, 2, 600).astype(np.int8)
    storage = GridStorage()
    position = rng.uniform(0, 1, size=(600, 3))
    first = CellList.build(position, 0.1, kind, storage=storage)
    kept = {name: first_array.base for name, first_array in
            (("order", first.order), ("cell_of", first.cell_of), ("cell_start", first.cell_start))}
    grew_each_time = []
    for moved in (position * 0.9,                                 # fewer cells: the same arrays
                  position[:550] + 0.01,                          # particles removed
                  position * np.array([1.0, 1.0, 1.5])):          # more cells than there is room for
        rebuilt = CellList.build(moved, 0.1, kind[:len(moved)], storage=storage)
        fresh = CellList.build(moved, 0.1, kind[:len(moved)])
        for name in ("cell_start", "order", "cell_of", "fluid_count", "wet"):
            np.testing.assert_array_equal(getattr(rebuilt, name), getattr(fresh, name), err_msg=name)
        np.testing.assert_array_equal(rebuilt.shape, fresh.shape)
        grew = rebuilt.shape.prod() + 1 > len(kept["cell_start"])
        assert (rebuilt.cell_start.base is kept["cell_start"]) != grew
        assert rebuilt.order.base is kept["order"] and rebuilt.cell_of.base is kept["cell_of"]
        grew_each_time.append(grew)
    assert grew_each_time == [False, False, True]


def test_the_step_grid_of_either_cell_size_gives_the_same_rates():
    """Cells of 2h or of h (Simulation.cell_reach) change which candidates are
    checked, not the sums."""
    from fsi.build.case import CaseBuilder
    from fsi.config import SPHParameters
    from fsi.sph.rates import FluidRates

    p = SPHParameters(dim=3, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.2, 0.1, 0.2)).add_tank((0, 0, 0), (0.3, 0.1, 0.24)).build("box")
    state = case.state
    state.velocity[:] = np.random.default_rng(5).normal(0.0, 0.05, state.velocity.shape) * state.fluid[:, None]
    results = []
    for reach in (1, 2):
        rates = FluidRates(p)(state, CellList.build(state.position, p.support_radius_m, state.kind, reach))
        results.append((rates.acceleration.copy(), rates.density_rate.copy(), rates.xsph_velocity.copy()))
    for coarse, fine in zip(*results):
        np.testing.assert_allclose(fine, coarse, rtol=1e-6, atol=1e-6 * np.abs(coarse).max())
