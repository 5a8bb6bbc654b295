"""The fluid around each fixed wall particle's mDBC ghost node, found once
within support + skin and reused while no fluid particle has moved more
than the skin since (a fixed wall's ghost nodes do not move, so only the
fluid closes the gap): the ghost-node fit (fsi.sph.terms.mdbc) then visits
a list instead of scanning the cells around the node. On dambreak3d (medium,
2 threads) the scan was most of the fit, and the fit most of what mDBC adds
to a DBC step: fitting from the node's cells took 53-77 ms a step, scanning
them alone 37-52 ms, where DBC's whole step took 140-160 ms.

Each row holds the particle indices in rising order (the fit's reads of
them go forwards through memory). A checkpoint keeps the positions the list
was built from and a continued run builds it from them: the fit's
vectorised sums group a row's terms by their place in the row, entries
beyond the support included, so a row with other such entries would sum
the same fluid in another order.

Built of a build's fluid, a list is for states whose particles change kind
only when their rows are renumbered: not for open boundaries, whose buffer
particles turn into fluid in place (fsi.system.Simulation gives those none).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from fsi.sph.groups import GhostRows, GridArrays
from fsi.sph.neighbors import CellList, cell_containing, cells_wet_within, fluid_near_point
from fsi.sph.pair_list import largest_displacement
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.terms.mdbc import deeper_than_support

FIXED = int(ParticleKind.FIXED_BOUNDARY)
FLUID = int(ParticleKind.FLUID)
#: a particle whose row is not listed (not a fixed wall particle with a ghost node): the fit
#: tests it and scans its node's cells
NOT_LISTED = -1


class GhostList:
    """partners   (P,) int32, the rows one after another: row k,
                  partners[row_start[k]:row_start[k] + counts[k]], holds the
                  indices of the fluid particles within support + skin of
                  particle k's ghost node, rising
    row_start  (N + 1,) int64, where each row begins
    counts     (N,) int32, each row's length; NOT_LISTED for a particle
               that is not a fixed wall particle with a ghost node; an
               empty row for one deeper than the support below its surface
               (fsi.sph.terms.mdbc.deeper_than_support: rho0 at once)
    fitted, dry, tested  (F,), (D,), (T,) int64: the rows with fluid in
               them, the empty ones, and the other boundary particles with
               a ghost node, whose cells the fit scans where they are wet
               (bodies', moving walls')
    position_at_build (N, 3) m, the positions it was built from
    """

    def __init__(self, support_m: float, skin_m: float, smoothing_length_m: float):
        if not skin_m > 0.0:
            raise ValueError(f"a ghost list needs a positive skin, got {skin_m!r} m")
        self.support_m, self.skin_m, self.smoothing_length_m = support_m, skin_m, smoothing_length_m
        self.partners = np.zeros(0, dtype=np.int32)
        self.row_start = np.zeros(1, dtype=np.int64)
        self.counts = np.zeros(0, dtype=np.int32)
        self.fitted = self.dry = self.tested = np.zeros(0, dtype=np.int64)
        self.position_at_build = np.zeros((0, 3))
        self.builds = 0
        self._built_for: tuple | None = None

    def stale(self, state: ParticleState) -> bool:
        """No list of `state`'s rows as they are numbered now, or a particle
        moved more than the skin since the build."""
        if not state.same_rows(self._built_for):
            return True
        return largest_displacement(state.position, self.position_at_build) > self.skin_m

    def update(self, state: ParticleState, cells: CellList) -> GhostRows:
        """The rows for `state` on `cells` (its grid), built anew where stale."""
        if self.stale(state):
            self.build(state, cells)
        return GhostRows(self.partners, self.row_start, self.counts, self.fitted, self.dry, self.tested)

    def build(self, state: ParticleState, cells: CellList, position: np.ndarray | None = None) -> None:
        """The rows of `state`'s particles at `position` (their own by
        default, or those a checkpoint kept) on `cells`, their grid."""
        position = state.position if position is None else position
        n = state.count
        radius = self.support_m + self.skin_m
        reach = int(np.ceil(radius / cells.cell_size - 1e-9))
        if len(self.counts) != n:
            self.counts = np.zeros(n, dtype=np.int32)
            self.row_start = np.zeros(n + 1, dtype=np.int64)
        arguments = (position, state.kind, state.ghost_offset, GridArrays.of(cells), reach, radius,
                     cells.fluid_count, cells_wet_within(cells, reach), self.smoothing_length_m)
        fill_ghost_rows(*arguments, self.row_start, self.partners, self.counts, False)
        self.row_start[0] = 0
        np.cumsum(np.maximum(self.counts, 0), out=self.row_start[1:])
        total = int(self.row_start[-1])
        if total > len(self.partners):
            self.partners = np.zeros(int(total * 1.25) + 1, dtype=np.int32)
        fill_ghost_rows(*arguments, self.row_start, self.partners, self.counts, True)
        # which rows the fit visits stays so until the next build: found here, not every step
        self.fitted = np.flatnonzero(self.counts > 0)
        self.dry = np.flatnonzero(self.counts == 0)
        with_ghost = np.any(state.ghost_offset != 0.0, axis=1)
        self.tested = np.flatnonzero((self.counts == NOT_LISTED) & (state.kind != FLUID) & with_ghost)
        if self.position_at_build.shape != state.position.shape:
            self.position_at_build = np.empty_like(state.position)
        self.position_at_build[:] = position
        self._built_for = state.rows_mark()
        self.builds += 1


@njit(cache=True, parallel=True)
def fill_ghost_rows(position, kind, ghost_offset, grid, reach, radius, fluid_count, wet, h, row_start, partners,
                    counts, fill):
    """counts of GhostList's rows (fill False), or the rows themselves at
    row_start (fill True), sorted; a node whose cell has no fluid within
    `reach` cells has an empty row and scans nothing, as does one deeper
    than the support. grid: fsi.sph.groups.GridArrays."""
    for k in prange(position.shape[0]):
        gx = ghost_offset[k, 0]
        gy = ghost_offset[k, 1]
        gz = ghost_offset[k, 2]
        if kind[k] != FIXED or (gx == 0.0 and gy == 0.0 and gz == 0.0):
            counts[k] = NOT_LISTED
            continue
        if deeper_than_support(gx, gy, gz, h):
            counts[k] = 0
            continue
        x = position[k, 0] + gx
        y = position[k, 1] + gy
        z = position[k, 2] + gz
        found = 0
        if wet[cell_containing(x, y, z, grid.origin, grid.cell_size, grid.shape)]:
            first = row_start[k]
            found = fluid_near_point(x, y, z, radius, reach, position, kind, grid, fluid_count, partners, first,
                                     fill)
            if fill and found > 1:
                partners[first:first + found].sort()
        counts[k] = found
