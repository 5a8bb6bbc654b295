"""Periodic boundaries along x and/or y, by periodic images, as DualSPHysics
makes them (Crespo et al. 2015, Sec. "periodic open boundaries"): before each
rate evaluation the particles within a band of the support of one face are
copied across the period to the far side of the other, and the pair loops
run over the real particles and their images together. A real particle near
a face so finds its neighbours across the period; the images' own rates are
discarded. A fluid particle that leaves the periodic interval is wrapped
back into it after the step.

The images are copied from the state as the rates will read it, so nothing
a kernel does needs to know about the period: the neighbour grid, the pair
loop, the Shepard filter and the mDBC ghost nodes see one larger set of
particles.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numba import njit, prange

from fsi.sph.particles import ParticleKind, ParticleState

AXIS_NAMES = {"x": 0, "y": 1}


@dataclass(frozen=True)
class PeriodicAxis:
    """Particles at lower_m + period and at lower_m along `axis` (0: x, 1:
    y) are the same: the interval [lower_m, upper_m) [m] repeats."""

    axis: int
    lower_m: float
    upper_m: float

    @property
    def period_m(self) -> float:
        return self.upper_m - self.lower_m

    @property
    def name(self) -> str:
        return "xy"[self.axis]


@njit(cache=True, parallel=True)
def _wrap_fluid(position, kind, axis, lower, upper):
    """Fluid particles outside [lower, upper) along `axis` moved by the period
    into it; returns how many moved."""
    period = upper - lower
    moved = 0
    for i in prange(position.shape[0]):
        if kind[i] != 0:
            continue
        x = position[i, axis]
        if x < lower or x >= upper:
            position[i, axis] = lower + (x - lower) % period
            moved += 1
    return moved


def wrap_fluid(state: ParticleState, axes: list[PeriodicAxis]) -> int:
    """Fluid particles that crossed a periodic face put back into the
    interval (their velocity and history unchanged); returns how many."""
    return sum(int(_wrap_fluid(state.position, state.kind, a.axis, a.lower_m, a.upper_m)) for a in axes)


class PeriodicImages:
    """Builds the state with images appended (rows 0..N-1 the real
    particles, unchanged; rows N.. images) and keeps which real row each
    image copies (`sources`) and its shift."""

    def __init__(self, axes: list[PeriodicAxis], band_m: float):
        """band_m [m]: the depth of the strip next to each face whose particles
        are copied: at least the kernel support."""
        self.axes = list(axes)
        self.band_m = float(band_m)
        self.sources = np.zeros(0, dtype=np.int64)      # (G,) the real row each image copies
        self.shifts = np.zeros((0, 3))                  # (G, 3) m, image position - source position

    def _images(self, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sources, shifts) of every image of the particles at `position`;
        an axis after the first also copies the images of the ones before
        (the corners of a doubly periodic domain)."""
        sources = np.arange(len(position))
        shifts = np.zeros((len(position), 3))
        for a in self.axes:
            x = position[sources, a.axis] + shifts[:, a.axis]
            low = np.flatnonzero(x < a.lower_m + self.band_m)
            high = np.flatnonzero(x >= a.upper_m - self.band_m)
            shift_low, shift_high = np.zeros((len(low), 3)), np.zeros((len(high), 3))
            shift_low[:, a.axis], shift_high[:, a.axis] = a.period_m, -a.period_m
            sources = np.concatenate([sources, sources[low], sources[high]])
            shifts = np.concatenate([shifts, shifts[low] + shift_low, shifts[high] + shift_high])
        real = len(position)
        return sources[real:], shifts[real:]

    def extend(self, state: ParticleState) -> ParticleState:
        """A new state: `state`'s rows, then their images."""
        self.sources, self.shifts = self._images(state.position)
        arrays = {}
        for f in fields(state):
            array = getattr(state, f.name)
            arrays[f.name] = np.concatenate([array, array[self.sources]]) if len(array) == state.count else array
        extended = ParticleState(**arrays)
        extended.position[state.count:] += self.shifts
        if len(extended.reference_position):
            extended.reference_position[state.count:] += self.shifts
        return extended

    def refresh(self, extended: ParticleState, real_count: int, names=("density", "velocity")) -> None:
        """Copy the named fields of the real rows onto their images again
        (after a pass that set them on the real rows, such as mDBC)."""
        for name in names:
            array = getattr(extended, name)
            array[real_count:] = array[self.sources]

    def copy_back(self, extended: ParticleState, state: ParticleState, names) -> None:
        """The named fields of the real rows of `extended` into `state`."""
        for name in names:
            getattr(state, name)[:] = getattr(extended, name)[:state.count]


def periodic_problems(axes: list[PeriodicAxis], state: ParticleState, dp: float, band_m: float, dim: int,
                      bodies_named: dict[int, str]) -> list[str]:
    """What makes a periodic case wrong, one sentence each (none: fine)."""
    problems = []
    seen = set()
    for a in axes:
        if a.axis in seen:
            problems.append(f"periodic axis {a.name} is given twice")
        seen.add(a.axis)
        if a.axis == 1 and dim == 2:
            problems.append("a 2D case lies in the x-z plane: only x can be periodic")
            continue
        if not a.upper_m > a.lower_m:
            problems.append(f"periodic {a.name}: upper {a.upper_m} m is not above lower {a.lower_m} m")
            continue
        cells = a.period_m / dp
        if abs(cells - round(cells)) > 1e-6 * max(cells, 1.0):
            problems.append(f"periodic {a.name}: the period {a.period_m:g} m is not a whole number of dp = {dp:g} m "
                            f"({cells:.4f}): the lattice would leave a gap or an overlap at the seam")
        if a.period_m < 2.0 * band_m:
            problems.append(f"periodic {a.name}: the period {a.period_m:g} m is shorter than twice the kernel "
                            f"support ({2 * band_m:g} m)")
        x = state.position[:, a.axis]
        outside = (x < a.lower_m) | (x >= a.upper_m)
        walls = outside & (state.kind != ParticleKind.FLUID)
        if walls.any():
            problems.append(f"periodic {a.name} over [{a.lower_m:g}, {a.upper_m:g}) m: {int(walls.sum())} boundary "
                            f"particles lie outside it, a wall across the periodic axis (a tank closes its ends: "
                            "build the floor and walls along the axis with add_boundary_block instead)")
        if (outside & (state.kind == ParticleKind.FLUID)).any():
            problems.append(f"periodic {a.name}: {int((outside & (state.kind == ParticleKind.FLUID)).sum())} fluid "
                            f"particles lie outside [{a.lower_m:g}, {a.upper_m:g}) m")
        near_face = (x < a.lower_m + band_m) | (x >= a.upper_m - band_m)
        for group in np.unique(state.group[near_face & (state.kind == ParticleKind.BODY_BOUNDARY)]):
            problems.append(f"body {bodies_named.get(int(group), group)!r} lies within the kernel support of the "
                            f"periodic {a.name} faces: a body crossing a periodic boundary is not supported")
    return problems


def bodies_near_faces(axes: list[PeriodicAxis], state: ParticleState, band_m: float) -> np.ndarray:
    """The groups of body particles within band_m of a periodic face (a
    body drifting onto the seam, which the run refuses to carry across)."""
    body = state.kind == ParticleKind.BODY_BOUNDARY
    if not body.any():
        return np.zeros(0, dtype=np.int64)
    near = np.zeros(state.count, dtype=bool)
    for a in axes:
        x = state.position[:, a.axis]
        near |= (x < a.lower_m + band_m) | (x >= a.upper_m - band_m)
    return np.unique(state.group[near & body])
