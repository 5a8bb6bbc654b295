"""Boxes on the particle lattice: the one convention by which CaseBuilder
fills a fluid block, a tank's walls and a boundary block.

A box [lower, upper] is filled from its lower corner with the particles
that fit: floor(extent / dp) along each axis, centred at lower + (k + 1/2)
dp, as DualSPHysics's GenCase fills a box with the points of its lattice.
A user gives sizes in metres and picks dp for accuracy, so an extent need
not be a whole number of dp: where it is not, the box that the particles
represent (`filled_box`) ends short of `upper` by less than dp. A tank's
upper walls stand on that face, and fluid that would lie in them is left
out (`CaseBuilder.build`). Where every extent is a whole number of dp this is
the lattice of the surfaces' convention in fsi.build.case, unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: how far [in dp] an extent may fall short of a whole number of dp and still
#: count as one: 0.6 / 0.005 is 119.99999999999999 in floating point
WHOLE_TOLERANCE = 1e-6


def cells_that_fit(extent_m: float, dp: float) -> int:
    """How many dp-cells fit in extent_m (floor, up to rounding error)."""
    return max(0, math.floor(extent_m / dp + WHOLE_TOLERANCE))


def filled_box(lower, upper, dp: float, dim: int) -> np.ndarray:
    """The upper corner of the box that `lattice(lower, upper)` fills:
    lower + floor(extent / dp) dp along each axis (upper itself where the
    extent is a whole number of dp; y untouched in 2D)."""
    lower = np.asarray(lower, dtype=float)
    filled = np.array(upper, dtype=float)
    for d in ([0, 2] if dim == 2 else [0, 1, 2]):
        extent = filled[d] - lower[d]
        cells = cells_that_fit(extent, dp)
        if abs(extent - cells * dp) > WHOLE_TOLERANCE * dp:      # whole extents keep their corner to the bit
            filled[d] = lower[d] + cells * dp
    return filled


def lattice(lower, upper, dp: float, dim: int) -> np.ndarray:
    """(M, 3) centres of the dp-cells that fit in the box [lower, upper],
    counted from its lower corner. (fsi.build.solids.lattice_points lays a
    lattice centred in a box or on a given origin, but fsi.build.solids
    imports trimesh, which a fluid-only case never loads.)"""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    axes = []
    for d in range(3):
        if dim == 2 and d == 1:
            axes.append(np.zeros(1))
            continue
        count = cells_that_fit(upper[d] - lower[d], dp)
        if count <= 0:
            return np.zeros((0, 3))
        axes.append(lower[d] + (np.arange(count) + 0.5) * dp)
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def whole_spacings(length_m: float, dp: float) -> float:
    """length_m rounded to the nearest whole number (at least one) of
    spacings dp: a scene that wants a box filled to its very faces at any dp
    (a scenario's reservoir, floor and walls) gives it such extents."""
    return max(1, round(length_m / dp)) * dp


@dataclass(frozen=True)
class FluidBlock:
    """A fluid block as asked (`add_fluid_block`) and as filled: corners [m]
    (3,) in the world frame."""

    lower_m: np.ndarray
    upper_m: np.ndarray                   # as asked
    filled_upper_m: np.ndarray            # the corner of the particles' box (see the module's docstring)
    particles: int                        # laid in the block, before any solid or tank wall took its place

    def extent_m(self, filled: bool = True) -> np.ndarray:
        """(3,) [m] the block's size along x, y, z, as filled or as asked (y 0 in 2D)."""
        return (self.filled_upper_m if filled else self.upper_m) - self.lower_m

    def volume_m3(self, dim: int, filled: bool = True) -> float:
        """[m^3; m^2, per metre of depth, in 2D] the block's volume, as filled or as asked."""
        return float(np.prod(self.extent_m(filled)[[0, 2] if dim == 2 else [0, 1, 2]]))

