"""Cell-linked list: particles binned into cubic cells of edge `cell_size`
= support / reach (reach 1: cells of 2h; reach 2: cells of h), sorted by cell
with x varying fastest, so that the 2 reach + 1 cells x-reach .. x+reach of
any row are one contiguous run of `order`.

Building is O(N); the pair loops then visit 2 reach + 1 rows in 2D and
(2 reach + 1)^2 in 3D. Finer cells check fewer candidates beyond the support
(3D: 125 h^3 instead of 216 h^3 around each particle) for more, shorter rows.
The hot loops cut each row to the cells the particle's sphere reaches
(clipped_row_range): in 3D cells of h that drops another third of the
candidates, with the same pairs in the same order.
A brute-force O(N^2) reference is kept for the tests.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange


#: particle and cell indices are 32-bit (4 B per particle less for each of
#: `order` and `cell_of` than 64-bit ones, and 4 B per cell for `cell_start`)
INDEX_LIMIT = np.iinfo(np.int32).max


@dataclass
class CellList:
    """Neighbour grid for one particle configuration.

    origin      (3,) m, lower corner of cell (0, 0, 0)
    cell_size   m
    reach       cells searched on each side of a particle's own (cell_size x reach >= support)
    shape       (3,) int, cells per axis
    cell_start  (ncells + 1,) int32, particles of cell c are order[cell_start[c]:cell_start[c+1]]
    order       (N,) int32, particle indices sorted by cell
    cell_of     (N,) int32, linear cell index of each particle
    fluid_count (ncells,) int32, fluid particles per cell (every particle
                counts as fluid when the kinds were not given)
    wet         (ncells,) bool, whether any cell within `reach` of each cell
                holds fluid: only there can a boundary particle have a fluid
                neighbour (the pair loops skip the dry walls on it)
    """

    origin: np.ndarray
    cell_size: float
    reach: int
    shape: np.ndarray
    cell_start: np.ndarray
    order: np.ndarray
    cell_of: np.ndarray
    fluid_count: np.ndarray
    wet: np.ndarray

    @classmethod
    def build(cls, position: np.ndarray, support: float, kind: np.ndarray | None = None,
              reach: int = 1, storage: "GridStorage | None" = None) -> "CellList":
        """The grid for neighbours within `support` (m), with cells of support / reach.
        storage: arrays to build into, kept from the last build (a stepping
        loop allocates no grid each step); the grid built before into the same
        storage is overwritten and must no longer be used."""
        cell_size = support / reach
        lower, upper = _bounds(position)
        lower -= 1e-6 * cell_size
        shape = (np.floor((upper - lower) / cell_size).astype(np.int64) + 1)
        ncells = int(np.prod(shape))
        if max(ncells, len(position)) > INDEX_LIMIT:
            raise ValueError(f"{len(position)} particles in {ncells} cells: the neighbour grid indexes "
                             f"with 32-bit integers (at most {INDEX_LIMIT}); a stray particle far from "
                             "the rest makes the grid this large")
        storage = storage if storage is not None else GridStorage()
        n = len(position)
        cell_of = storage.take("cell_of", n, np.int32)
        order = storage.take("order", n, np.int32)
        cell_start = storage.take("cell_start", ncells + 1, np.int32)
        fluid_count = storage.take("fluid_count", ncells, np.int32)
        _assign_cells(position, lower, cell_size, shape, cell_of)
        # no kinds: every particle counts as fluid
        _counting_sort(cell_of, kind if kind is not None else _NO_KINDS, cell_start, order, fluid_count)
        wet = storage.take("wet", ncells, np.bool_)
        mark_cells_near(fluid_count, shape, reach, wet, storage.take("wet_along_x", ncells, np.bool_),
                        storage.take("wet_along_y", ncells, np.bool_))
        return cls(lower, float(cell_size), int(reach), shape, cell_start, order, cell_of, fluid_count, wet)


_NO_KINDS = np.zeros(0, dtype=np.int8)


class GridStorage:
    """The arrays a CellList is built into, kept between builds. Each is
    reallocated only when a build needs more room than it has (the cell
    count follows the particles' bounding box, so it gets some headroom)."""

    #: extra room given to an array that has to grow
    HEADROOM = 1.05

    def __init__(self):
        self._arrays: dict[str, np.ndarray] = {}

    def take(self, name: str, length: int, dtype) -> np.ndarray:
        """A view of `length` elements of the array called `name`."""
        array = self._arrays.get(name)
        if array is None or len(array) < length:
            self._arrays.pop(name, None)          # the old one goes before the new one is made
            array = np.empty(int(length * self.HEADROOM) + 1, dtype=dtype)
            self._arrays[name] = array
        return array[:length]


@njit(cache=True, parallel=True)
def _bounds(position):
    """Lower and upper corner (3,) of the particles' bounding box."""
    x0 = y0 = z0 = np.inf
    x1 = y1 = z1 = -np.inf
    for i in prange(position.shape[0]):
        x0 = min(x0, position[i, 0])
        y0 = min(y0, position[i, 1])
        z0 = min(z0, position[i, 2])
        x1 = max(x1, position[i, 0])
        y1 = max(y1, position[i, 1])
        z1 = max(z1, position[i, 2])
    return np.array([x0, y0, z0]), np.array([x1, y1, z1])


@njit(cache=True, parallel=True)
def _assign_cells(position, origin, cell_size, shape, cell_of):
    inverse = 1.0 / cell_size
    for i in prange(position.shape[0]):
        ix = min(int((position[i, 0] - origin[0]) * inverse), shape[0] - 1)
        iy = min(int((position[i, 1] - origin[1]) * inverse), shape[1] - 1)
        iz = min(int((position[i, 2] - origin[2]) * inverse), shape[2] - 1)
        cell_of[i] = ix + shape[0] * (iy + shape[1] * iz)


@njit(cache=True)
def _counting_sort(cell_of, kind, cell_start, order, fluid_count):
    """Fill cell_start (ncells + 1), order (N, by cell, rising index within a
    cell) and fluid_count (ncells: kind 0 particles, or all where `kind` is
    empty), in place."""
    ncells = fluid_count.shape[0]
    n = cell_of.shape[0]
    all_fluid = kind.shape[0] == 0
    cell_start[:] = 0
    fluid_count[:] = 0
    # The particles are mostly in cell order already (re-sorted every few
    # steps), so they come in runs of one cell: counted in registers and
    # added once a run, not one increment of the same counter after another
    # (each waiting for the last one's store).
    i = 0
    while i < n:
        c = cell_of[i]
        run_end = i + 1
        while run_end < n and cell_of[run_end] == c:
            run_end += 1
        fluid = run_end - i
        if not all_fluid:
            fluid = 0
            for k in range(i, run_end):
                fluid += kind[k] == 0
        cell_start[c] += run_end - i
        fluid_count[c] += fluid
        i = run_end
    # cell_start[c] = end of cell c; filling from the last particle back
    # leaves it at the start of c (no cursor array)
    for c in range(1, ncells):
        cell_start[c] += cell_start[c - 1]
    cell_start[ncells] = n
    i = n - 1
    while i >= 0:
        c = cell_of[i]
        slot = cell_start[c]
        while i >= 0 and cell_of[i] == c:
            slot -= 1
            order[slot] = i
            i -= 1
        cell_start[c] = slot


def cells_wet_within(cells: "CellList", reach: int) -> np.ndarray:
    """(ncells,) bool: whether fluid lies in a cell within `reach` cells of
    each cell of `cells` (its own `wet` where the reach is its own)."""
    if reach == cells.reach:
        return cells.wet
    ncells = len(cells.fluid_count)
    wet = np.zeros(ncells, dtype=np.bool_)
    mark_cells_near(cells.fluid_count, cells.shape, reach, wet, np.zeros(ncells, dtype=np.bool_),
                    np.zeros(ncells, dtype=np.bool_))
    return wet


@njit(cache=True, parallel=True)
def mark_cells_near(fluid_count, shape, reach, wet, along_x, along_y):
    """wet[c]: whether a cell of the block of cells within `reach` of c (cut
    to the grid) holds fluid (or whatever fluid_count counts: the
    no-penetration pass gives it the first wall layer's particles). The block's "any" is taken one axis at a time,
    each as a count over a window sliding along the axis (a few operations a
    cell, where asking each dry boundary particle's own block, 125 cells in
    3D, took 5 % of the 3D step)."""
    nx = shape[0]
    ny = shape[1]
    nz = shape[2]
    for line in prange(ny * nz):                  # along x: fluid_count > 0 -> along_x
        row = nx * line
        inside = 0
        for jx in range(min(reach, nx - 1) + 1):
            inside += fluid_count[row + jx] > 0
        for ix in range(nx):
            along_x[row + ix] = inside > 0
            if ix + reach + 1 < nx:
                inside += fluid_count[row + ix + reach + 1] > 0
            if ix - reach >= 0:
                inside -= fluid_count[row + ix - reach] > 0
    if ny > 1:
        for iz in prange(nz):                     # along y: along_x -> along_y
            _slide_window(along_x, along_y, nx * ny * iz, nx, ny, nx, reach)
        for iy in prange(ny):                     # along z: along_y -> wet
            _slide_window(along_y, wet, nx * iy, nx, nz, nx * ny, reach)
    else:                                         # a 2D grid, one cell deep in y: along z only
        _slide_window(along_x, wet, 0, nx, nz, nx, reach)


@njit(cache=True, inline="always")
def _slide_window(source, target, first, width, length, stride, reach):
    """target[first + i + stride k] = any of source[first + i + stride j] over
    |j - k| <= reach (cut to 0..length - 1), for i < width: the window slides
    along k for all i at once (i is contiguous in memory)."""
    inside = np.zeros(width, dtype=np.int32)
    for j in range(min(reach, length - 1) + 1):
        for i in range(width):
            inside[i] += source[first + stride * j + i]
    for k in range(length):
        base = first + stride * k
        for i in range(width):
            target[base + i] = inside[i] > 0
        if k + reach + 1 < length:
            entering = first + stride * (k + reach + 1)
            for i in range(width):
                inside[i] += source[entering + i]
        if k - reach >= 0:
            leaving = first + stride * (k - reach)
            for i in range(width):
                inside[i] -= source[leaving + i]


@njit(cache=True, inline="always")
def row_count(shape, reach, later_half=False):
    """How many rows of cells (dy, dz) around a particle's cell can hold its
    neighbours, each row reach cells either side in x: (2 reach_y + 1) x
    (2 reach + 1), with reach_y = 0 on a grid one cell deep in y (2D).
    later_half: only the rows from its own on (dz >= 0), for the pairs with
    the particles after it in the cell order (skip the rows that
    earlier_row names). With row_offsets, the one neighbour-loop pattern:

        for row in range(row_count(shape, reach)):
            dy, dz = row_offsets(row, shape, reach)
            start, end = row_range(cell_start, shape, cell, dy, dz, reach)   # or clipped_row_range
            for k in range(start, end):
                b = order[k]
                ...
    """
    width = 2 * (reach if shape[1] > 1 else 0) + 1
    return (reach + 1 if later_half else 2 * reach + 1) * width


@njit(cache=True, inline="always")
def row_offsets(row, shape, reach, later_half=False):
    """(dy, dz) of the row-th row of row_count, z outermost, y within."""
    reach_y = reach if shape[1] > 1 else 0
    width = 2 * reach_y + 1
    return row % width - reach_y, row // width - (0 if later_half else reach)


@njit(cache=True, inline="always")
def earlier_row(dy, dz):
    """A row of the later half's own layer that lies before the particle's own row."""
    return dz == 0 and dy < 0


@njit(cache=True, inline="always")
def row_range(cell_start, shape, cell, dy, dz, reach):
    """Start and end in `order` of cells (x-reach..x+reach, y+dy, z+dz)
    around `cell`; an empty range where the row falls outside the grid."""
    return cells_range(cell_start, shape, cell, dy, dz, -reach, reach)


@njit(cache=True, inline="always")
def cells_range(cell_start, shape, cell, dy, dz, low, high):
    """Start and end in `order` of cells (x+low..x+high, y+dy, z+dz)
    around `cell`, cut to the grid; an empty range where nothing is left."""
    first, stop = row_cells(shape, cell, dy, dz, low, high)
    if first >= stop:
        return 0, 0
    return cell_start[first], cell_start[stop]


@njit(cache=True, inline="always")
def row_cells(shape, cell, dy, dz, low, high):
    """The linear indices first..stop-1 of cells (x+low..x+high, y+dy,
    z+dz) around `cell`, cut to the grid; (0, 0) where nothing is left."""
    nx = shape[0]
    ny = shape[1]
    ix = cell % nx
    jy = (cell // nx) % ny + dy
    jz = cell // (nx * ny) + dz
    first_x = max(ix + low, 0)
    last_x = min(ix + high, nx - 1)
    if jy < 0 or jy >= ny or jz < 0 or jz >= shape[2] or first_x > last_x:
        return 0, 0
    row = nx * (jy + ny * jz)
    return row + first_x, row + last_x + 1


@njit(cache=True, inline="always")
def offset_in_cell(x, y, z, origin, inverse_cell_size, shape, cell):
    """Where a point lies in its cell, in cell edges from the cell's lower
    corner (each 0..1 for a point binned into that cell)."""
    nx = shape[0]
    ny = shape[1]
    return ((x - origin[0]) * inverse_cell_size - cell % nx,
            (y - origin[1]) * inverse_cell_size - (cell // nx) % ny,
            (z - origin[2]) * inverse_cell_size - cell // (nx * ny))


@njit(cache=True, inline="always")
def clipped_row_range(cell_start, shape, cell, offset_x, offset_y, offset_z, dy, dz, reach, radius_cells):
    """row_range, cut to the cells of the row that a sphere of radius_cells
    (in cell edges) about a point at offset_* in `cell` (offset_in_cell)
    reaches (clipped_row_cells). In 3D cells of h this leaves about two
    thirds of the candidates of whole rows (fewer distance tests beyond the
    support); an empty range where the row lies beyond the radius."""
    first, stop = clipped_row_cells(shape, cell, offset_x, offset_y, offset_z, dy, dz, reach, radius_cells)
    if first >= stop:
        return 0, 0
    return cell_start[first], cell_start[stop]


@njit(cache=True, inline="always")
def clipped_row_cells(shape, cell, offset_x, offset_y, offset_z, dy, dz, reach, radius_cells):
    """The linear indices first..stop-1 of the cells of row (dy, dz) around
    `cell` that a sphere of radius_cells (in cell edges) about a point at
    offset_* in `cell` reaches: the row's cells lie gap_y and gap_z away from
    the point, so only the point's x +- sqrt(radius^2 - gap_y^2 - gap_z^2)
    can hold a neighbour; (0, 0) where none does or the row is off the grid."""
    gap_y = max(dy - offset_y, offset_y - dy - 1.0, 0.0)
    gap_z = max(dz - offset_z, offset_z - dz - 1.0, 0.0)
    radius = radius_cells * (1.0 + 1e-9)          # a margin for the rounding of the offsets
    rest = radius * radius - gap_y * gap_y - gap_z * gap_z
    if rest <= 0.0:
        return 0, 0
    half_width = math.sqrt(rest)
    low = max(int(math.floor(offset_x - half_width)), -reach)
    high = min(int(math.floor(offset_x + half_width)), reach)
    return row_cells(shape, cell, dy, dz, low, high)


@njit(cache=True)
def fluid_near_point(x, y, z, radius, reach, position, kind, grid, fluid_count, found, first, fill):
    """How many fluid particles lie within radius [m] of the point (x, y, z),
    from the cells within `reach` of its own on `grid` (fsi.sph.groups.
    GridArrays) that hold fluid (fluid_count (cells,), CellList's), in the
    grid's order; with fill, their indices go to found[first:]."""
    cell = cell_containing(x, y, z, grid.origin, grid.cell_size, grid.shape)
    inverse_cell_size = 1.0 / grid.cell_size
    offset_x, offset_y, offset_z = offset_in_cell(x, y, z, grid.origin, inverse_cell_size, grid.shape, cell)
    radius2 = radius * radius
    count = 0
    for row in range(row_count(grid.shape, reach)):
        dy, dz = row_offsets(row, grid.shape, reach)
        low, stop = clipped_row_cells(grid.shape, cell, offset_x, offset_y, offset_z, dy, dz, reach,
                                      radius * inverse_cell_size)
        for c in range(low, stop):
            if fluid_count[c] == 0:          # a cell of wall alone: half the support of a node by a wall
                continue
            for n in range(grid.cell_start[c], grid.cell_start[c + 1]):
                a = grid.order[n]
                if kind[a] != 0:             # not fluid (kind 0)
                    continue
                rx = position[a, 0] - x
                ry = position[a, 1] - y
                rz = position[a, 2] - z
                if rx * rx + ry * ry + rz * rz < radius2:
                    if fill:
                        found[first + count] = a
                    count += 1
    return count


@njit(cache=True, inline="always")
def cell_containing(x, y, z, origin, cell_size, shape):
    """Linear index of the cell holding a point, clamped onto the grid (a
    point off the grid then searches the nearest cells, whose particles the
    distance test still filters)."""
    ix = min(max(int(math.floor((x - origin[0]) / cell_size)), 0), shape[0] - 1)
    iy = min(max(int(math.floor((y - origin[1]) / cell_size)), 0), shape[1] - 1)
    iz = min(max(int(math.floor((z - origin[2]) / cell_size)), 0), shape[2] - 1)
    return ix + shape[0] * (iy + shape[1] * iz)


@njit(cache=True, parallel=True)
def _neighbour_pass(position, fluid, cell_start, order, cell_of, shape, reach, radius, offsets, neighbours, counts):
    """Count the neighbours of each particle (where `fluid` is not empty,
    only those it has a pair with: one of the two fluid); where `neighbours`
    is not empty, also write them from offsets[a] on."""
    radius2 = radius * radius
    fill = neighbours.shape[0] > 0
    wet_pairs_only = fluid.shape[0] > 0
    for a in prange(position.shape[0]):
        found = 0
        for row in range(row_count(shape, reach)):
            dy, dz = row_offsets(row, shape, reach)
            start, end = row_range(cell_start, shape, cell_of[a], dy, dz, reach)
            for k in range(start, end):
                b = order[k]
                if b == a or (wet_pairs_only and not (fluid[a] or fluid[b])):
                    continue
                dx = position[a, 0] - position[b, 0]
                dyv = position[a, 1] - position[b, 1]
                dzv = position[a, 2] - position[b, 2]
                if dx * dx + dyv * dyv + dzv * dzv < radius2:
                    if fill:
                        neighbours[offsets[a] + found] = b
                    found += 1
        counts[a] = found


def neighbour_lists(position: np.ndarray, radius: float, reach: int = 1) -> list[np.ndarray]:
    """Sorted neighbour indices (r < radius, self excluded) of every particle,
    found with the cell list. Used by tests, probes and diagnostics."""
    cells = CellList.build(position, radius, reach=reach)
    counts = np.zeros(len(position), dtype=np.int64)
    arguments = (position, _EVERY_PAIR, cells.cell_start, cells.order, cells.cell_of, cells.shape, cells.reach, radius)
    no_slots = np.empty(0, dtype=np.int64)
    _neighbour_pass(*arguments, no_slots, no_slots, counts)      # count only
    offsets = np.concatenate([[0], np.cumsum(counts)])
    flat = np.empty(offsets[-1], dtype=np.int64)
    _neighbour_pass(*arguments, offsets[:-1].copy(), flat, counts)
    return [np.sort(flat[offsets[i]:offsets[i + 1]]) for i in range(len(position))]


def count_interacting_pairs(position: np.ndarray, fluid: np.ndarray, radius: float) -> int:
    """The pairs closer than `radius` with a fluid particle in them (the
    pairs the pair loop evaluates; two boundary particles have none), each
    once."""
    cells = CellList.build(position, radius)
    counts = np.zeros(len(position), dtype=np.int64)
    no_slots = np.empty(0, dtype=np.int64)
    _neighbour_pass(position, np.asarray(fluid, dtype=np.bool_), cells.cell_start, cells.order, cells.cell_of,
                    cells.shape, cells.reach, radius, no_slots, no_slots, counts)
    return int(counts.sum()) // 2            # each pair seen from both sides


_EVERY_PAIR = np.zeros(0, dtype=np.bool_)
