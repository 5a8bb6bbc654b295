"""A Verlet pair list with a skin (Verlet 1967, as molecular dynamics codes
keep one): the pairs the pair loop takes, found once within support + skin
and reused while no particle has moved more than half the skin since, so
that no pair within the support can be missing (each of its two particles
has closed the gap by at most skin / 2).

The pair loop then visits a particle's partners instead of scanning its
cells. In the 2D bench dam break two thirds of a cell scan's candidates lie
beyond the support, and the pair loop over the list takes about a fifth less
time than the scan; in the 3D dam break the step is 1.3-1.4 times faster,
since a wall particle's candidates, mostly walls, are scanned only at a
build (docs/performance.md). The list costs 4 B per listed pair, its rows end
to end: about 100 B per particle in 2D and 410 B in 3D at 1e6 particles.

Rows follow the cell order of the step's grid at the build, which right after
a re-sort is the particles' own order: row k holds the particle order[k]'s
partners, as positions in that order, all later than k, rising; the pair
loop's tasks are runs of that order."""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fsi.sph.neighbors import (CellList, cells_wet_within, clipped_row_range, earlier_row, offset_in_cell, row_count,
                               row_offsets)
from fsi.sph.particles import ParticleKind, ParticleState

FLUID = int(ParticleKind.FLUID)


class PairList:
    """partners    (P,) int32, the rows one after another: row k,
                   partners[row_start[k]:row_start[k] + counts[k]], holds the
                   positions in `order` of the later particles within
                   support + skin of particle order[k] that it interacts
                   with (one of the two fluid), rising; a dry wall
                   particle's row is empty. Its capacity grows to the
                   pairs found, with room to spare.
    row_start   (N + 1,) int64, where each row begins
    counts      (N,) int32, the length of each row
    order       (N,) int32, the cell order of the grid the list was built
                on (a copy: the grid is rebuilt every step)
    reach       cells of that grid searched on each side for support + skin
    position_at_build (N, 3) m, the positions it was built from (a
                checkpoint keeps them: the same positions give the same
                grid and so the same list)
    """

    #: room beyond the pairs found, so that a denser spot does not reallocate at once
    CAPACITY_HEADROOM = 1.25

    def __init__(self, support_m: float, skin_m: float):
        if not skin_m > 0.0:
            raise ValueError(f"a pair list needs a positive skin, got {skin_m!r} m")
        self.support_m = support_m
        self.skin_m = skin_m
        self.partners = np.zeros(0, dtype=np.int32)
        self.row_start = np.zeros(1, dtype=np.int64)
        self.counts = np.zeros(0, dtype=np.int32)
        self.order = np.zeros(0, dtype=np.int32)
        self.reach = 0
        self.builds = 0                                 # how often the list was found anew
        self.position_at_build = np.zeros((0, 3))
        self._built_for: tuple | None = None            # the rows_mark of the state the list holds rows of

    def stale(self, state: ParticleState) -> bool:
        """Whether the list may miss a pair of `state`: no list yet, the
        state's rows renumbered (a re-sort, particles removed) or another
        state, or a particle moved more than skin / 2 since the last build."""
        if not self.built_for(state):
            return True
        return largest_displacement(state.position, self.position_at_build) > 0.5 * self.skin_m

    def update(self, state: ParticleState, cells: CellList) -> bool:
        """Build the list anew from `cells` (the grid of state's positions)
        where it is stale; returns whether it was built."""
        if not self.stale(state):
            return False
        self.build(state, cells, state.position)
        return True

    def build(self, state: ParticleState, cells: CellList, position: np.ndarray) -> None:
        """The list of `state`'s rows from the particles at `position` (its
        own, or those a checkpoint kept) and `cells`, their grid."""
        n = state.count
        radius = self.support_m + self.skin_m
        self.reach = int(math.ceil(radius / cells.cell_size - 1e-9))
        if len(self.counts) != n:
            self.counts = np.zeros(n, dtype=np.int32)
            self.order = np.zeros(n, dtype=np.int32)
            self.position_at_build = np.zeros((n, 3))
            self.row_start = np.zeros(n + 1, dtype=np.int64)
        arguments = (position, state.kind, cells.cell_start, cells.order, cells.cell_of, cells.shape,
                     cells.origin, cells.cell_size, self.reach, radius, cells_wet_within(cells, self.reach))
        # two passes, counting then filling: rows laid end to end take the pairs' 4 B each and no
        # more (a rectangle as wide as the longest row took 2.9 times that in the 3D CaseDambreak, 1.7 in
        # the 3D bench dam break at 1e6 particles, 1.3 in 2D)
        fill_pairs(*arguments, self.row_start, self.partners, self.counts, False)
        self.row_start[0] = 0
        np.cumsum(self.counts, out=self.row_start[1:])
        total = int(self.row_start[-1])
        if total > len(self.partners):
            self.partners = np.zeros(int(total * self.CAPACITY_HEADROOM) + 1, dtype=np.int32)
        fill_pairs(*arguments, self.row_start, self.partners, self.counts, True)
        self.order[:] = cells.order
        self.position_at_build[:] = position
        self._built_for = state.rows_mark()
        self.builds += 1

    def built_for(self, state: ParticleState) -> bool:
        """Whether the list holds rows of `state` as its rows are numbered now."""
        return state.same_rows(self._built_for)


@njit(cache=True, parallel=True)
def fill_pairs(position, kind, cell_start, order, cell_of, shape, origin, cell_size, reach, radius, wet,
               row_start, partners, counts, fill):
    """counts of PairList's rows (fill False), or the rows themselves at
    row_start (fill True), from the later half of each particle's cells
    (fsi.sph.pair_kernel.pair_rates takes the same), each row of cells cut
    to what the radius reaches. A wall particle of a cell that is not `wet`
    (no fluid in the cells within reach) has no row and scans nothing."""
    radius2 = radius * radius
    inverse_cell_size = 1.0 / cell_size
    radius_cells = radius * inverse_cell_size
    for ka in prange(order.shape[0]):
        a = order[ka]
        fluid_a = kind[a] == FLUID
        found = 0
        if not (fluid_a or wet[cell_of[a]]):
            counts[ka] = 0
            continue
        first = row_start[ka]
        offset_x, offset_y, offset_z = offset_in_cell(position[a, 0], position[a, 1], position[a, 2], origin,
                                                      inverse_cell_size, shape, cell_of[a])
        for row in range(row_count(shape, reach, True)):
            dy, dz = row_offsets(row, shape, reach, True)
            if earlier_row(dy, dz):
                continue
            start, end = clipped_row_range(cell_start, shape, cell_of[a], offset_x, offset_y, offset_z,
                                           dy, dz, reach, radius_cells)
            for k in range(max(start, ka + 1), end):
                b = order[k]
                if not (fluid_a or kind[b] == FLUID):
                    continue                              # boundary pairs do not interact
                rx = position[a, 0] - position[b, 0]
                ry = position[a, 1] - position[b, 1]
                rz = position[a, 2] - position[b, 2]
                if rx * rx + ry * ry + rz * rz < radius2:
                    if fill:
                        partners[first + found] = k
                    found += 1
        counts[ka] = found


@njit(cache=True, parallel=True)
def largest_displacement(position, position_at_build):
    """max |r - r_build| over the particles [m]."""
    largest2 = 0.0
    for i in prange(position.shape[0]):
        dx = position[i, 0] - position_at_build[i, 0]
        dy = position[i, 1] - position_at_build[i, 1]
        dz = position[i, 2] - position_at_build[i, 2]
        largest2 = max(largest2, dx * dx + dy * dy + dz * dz)
    return np.sqrt(largest2)
