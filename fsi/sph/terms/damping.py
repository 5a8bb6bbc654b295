"""Passive wave absorption: a damping zone, the sponge layer at the end of a
numerical flume (Altomare et al. 2017, "Long-crested wave generation and
absorption for SPH-based DualSPHysics model", Coastal Engineering 127; the
damping zones of DualSPHysics: limitmin, limitmax, overlimit, redumax).

The zone runs from a start plane to an end plane, a distance L apart along
the unit normal n from start to end. Each step, every fluid particle at
s = n . (r - r_start) in (0, L + overlimit] has its velocity reduced as
    v <- v (1 - dt beta f(s)),   f = (s / L)^2 inside the zone, 1 past its end
so that a wave entering it loses its energy gradually (a quadratic ramp does
not reflect the way an abrupt wall of damping would) and the water past the
end is held almost still. beta [1/s] is the largest reduction rate (10, as
DualSPHysics's default redumax); dt beta stays far below 1 at any stable dt.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from fsi.config import ConfigError
from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)


@dataclass(frozen=True)
class DampingZone:
    """A damping zone between two planes (module docstring).

    start_m           (3,) m, a point of the plane where the damping starts (f = 0)
    end_m             (3,) m, the point of the plane where it is full (f = 1); the
                      zone's normal runs from start_m to end_m
    overlimit_m       m, how far past the end plane the full damping goes on
                      (0: it stops there)
    reduction_per_s   1/s, beta, the largest reduction rate
    """

    start_m: tuple
    end_m: tuple
    overlimit_m: float = 0.0
    reduction_per_s: float = 10.0

    def __post_init__(self):
        start, end = np.asarray(self.start_m, dtype=float), np.asarray(self.end_m, dtype=float)
        if start.shape != (3,) or end.shape != (3,) or not (np.all(np.isfinite(start)) and np.all(np.isfinite(end))):
            raise ConfigError(f"a damping zone's start_m and end_m are finite (x, y, z) points [m], "
                              f"got {self.start_m!r} and {self.end_m!r}")
        if not np.linalg.norm(end - start) > 0:
            raise ConfigError("a damping zone's end_m must differ from its start_m: the zone runs from one "
                              "plane to the other")
        if not (math.isfinite(self.overlimit_m) and self.overlimit_m >= 0):
            raise ConfigError(f"a damping zone's overlimit_m must be >= 0, got {self.overlimit_m!r}")
        if not (math.isfinite(self.reduction_per_s) and self.reduction_per_s > 0):
            raise ConfigError(f"a damping zone's reduction_per_s must be positive, got {self.reduction_per_s!r}")
        object.__setattr__(self, "start_m", tuple(float(v) for v in start))
        object.__setattr__(self, "end_m", tuple(float(v) for v in end))

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.subtract(self.end_m, self.start_m)))

    @property
    def normal(self) -> np.ndarray:
        """(3,) the unit normal from the start plane to the end plane."""
        return np.subtract(self.end_m, self.start_m) / self.length_m

    def reduction(self, position: np.ndarray) -> np.ndarray:
        """f(s) of each point (M, 3) [m]: 0 outside the zone, (s / L)^2 in it, 1 past its end up to overlimit_m."""
        s = (np.asarray(position, dtype=float) - self.start_m) @ self.normal
        f = np.minimum(s / self.length_m, 1.0) ** 2
        return np.where((s > 0) & (s <= self.length_m + self.overlimit_m), f, 0.0)


def apply_damping(state, zones, dt: float) -> None:
    """Reduce the fluid's velocity in every damping zone over a step dt [s]."""
    for zone in zones:
        damp_velocities(state.position, state.velocity, state.kind, np.asarray(zone.start_m), zone.normal,
                        zone.length_m, zone.overlimit_m, dt * zone.reduction_per_s)


@njit(cache=True, parallel=True)
def damp_velocities(position, velocity, kind, start, normal, length, overlimit, rate_dt):
    """v <- v max(0, 1 - rate_dt f(s)) for the fluid particles in one zone."""
    for a in prange(position.shape[0]):
        if kind[a] != FLUID:
            continue
        s = ((position[a, 0] - start[0]) * normal[0] + (position[a, 1] - start[1]) * normal[1]
             + (position[a, 2] - start[2]) * normal[2])
        if s <= 0.0 or s > length + overlimit:
            continue
        ramp = min(s / length, 1.0)
        keep = max(0.0, 1.0 - rate_dt * ramp * ramp)
        for d in range(3):
            velocity[a, d] = velocity[a, d] * keep
