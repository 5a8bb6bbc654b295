"""The particle passes of the open boundaries (fsi.sph.open_boundary): each
a loop over a buffer's rows, or one over all particles for what only a full
pass finds (the fluid inside an outlet, the level at a plane). Serial: the
buffers hold a few hundred particles, and a full pass's few microseconds
cost less than a parallel region's start.

position (N, 3) m, velocity (N, 3) m/s, density (N,) kg/m^3, kind (N,) and
group (N,) are the ParticleState's arrays; rows (M,) int64 index them; a
zone's extent is (lower (3,) m, upper (3,) m, other), other the horizontal
axis across the flow, or -1 in 2D (z only)."""
from __future__ import annotations

import numpy as np
from numba import njit

from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)
BUFFER = int(ParticleKind.BUFFER)


@njit(cache=True)
def _across(position, a, lower, upper, other):
    if position[a, 2] < lower[2] or position[a, 2] > upper[2]:
        return False
    return other < 0 or lower[other] <= position[a, other] <= upper[other]


@njit(cache=True)
def highest_fluid_near_plane(position, kind, axis, plane, reach, lower, upper, other):
    """max z [m] of the fluid within `reach` of the plane (along `axis`) and
    inside the zone's extent across the flow; -inf where there is none."""
    highest = -np.inf
    for a in range(position.shape[0]):
        if kind[a] == FLUID and abs(position[a, axis] - plane) <= reach and _across(position, a, lower, upper, other):
            highest = max(highest, position[a, 2])
    return highest


@njit(cache=True)
def fluid_inside_zone(position, kind, axis, direction, plane, thickness, lower, upper, other):
    """Rows of the fluid particles downstream of an outlet's plane, inside
    its box: 0 < s <= thickness and within its extent across (one pass)."""
    found = np.empty(position.shape[0], dtype=np.int64)
    count = 0
    for a in range(position.shape[0]):
        if kind[a] != FLUID:
            continue
        s = direction * (position[a, axis] - plane)
        if 0.0 < s <= thickness and _across(position, a, lower, upper, other):
            found[count] = a
            count += 1
    return found[:count]


@njit(cache=True)
def buffer_members(kind, group, boundary_count):
    """(start (B + 1,), rows): the rows of boundary b's buffer particles are
    rows[start[b]:start[b + 1]], rising (two passes, no sort)."""
    start = np.zeros(boundary_count + 1, dtype=np.int64)
    for a in range(kind.shape[0]):
        if kind[a] == BUFFER and 0 <= group[a] < boundary_count:
            start[group[a] + 1] += 1
    for b in range(boundary_count):
        start[b + 1] += start[b]
    rows = np.empty(start[boundary_count], dtype=np.int64)
    fill = start[:boundary_count].copy()
    for a in range(kind.shape[0]):
        if kind[a] == BUFFER and 0 <= group[a] < boundary_count:
            rows[fill[group[a]]] = a
            fill[group[a]] += 1
    return start, rows


@njit(cache=True)
def impose_hydrostatic(rows, position, density, velocity, level, rho0, rho0_g, tait_b, inverse_gamma, axis,
                       signed_velocity, set_velocity):
    """Density rho0 (1 + rho0 g (level - z)^+ / B)^(1/gamma) (the Tait EOS
    inverted for the hydrostatic pressure) on `rows`; with set_velocity, the
    velocity signed_velocity [m/s] along `axis` and none across."""
    for i in range(rows.shape[0]):
        a = rows[i]
        head = max(level - position[a, 2], 0.0)
        density[a] = rho0 * (1.0 + rho0_g * head / tait_b) ** inverse_gamma
        if set_velocity:
            for d in range(3):
                velocity[a, d] = 0.0
            velocity[a, axis] = signed_velocity


@njit(cache=True)
def set_ghost_offsets(rows, position, ghost_offset, axis, direction, plane, least):
    """Each outlet particle's mirror image across the plane, as an mDBC
    ghost offset: -2 s n, s its distance past the plane (at least `least`)."""
    for i in range(rows.shape[0]):
        a = rows[i]
        s = direction * (position[a, axis] - plane)
        ghost_offset[a, axis] = -2.0 * direction * max(s, least)


@njit(cache=True)
def clear_rows(array, rows):
    for i in range(rows.shape[0]):
        for d in range(array.shape[1]):
            array[rows[i], d] = 0.0


@njit(cache=True)
def move_inlet(rows, position, axis, direction, plane, step):
    """Move an inlet's buffer `step` [m] along its flow; the rows now past the plane."""
    crossed = np.empty(rows.shape[0], dtype=np.int64)
    count = 0
    for i in range(rows.shape[0]):
        a = rows[i]
        position[a, axis] += direction * step
        if direction * (position[a, axis] - plane) > 0.0:
            crossed[count] = a
            count += 1
    return crossed[:count]


@njit(cache=True)
def move_outlet(rows, position, velocity, dt, axis, direction, plane, thickness, lower, upper, other):
    """Move an outlet's buffer with its velocity over dt; (the rows back
    upstream of the plane, the rows past the back of the zone or out of its
    sides)."""
    back = np.empty(rows.shape[0], dtype=np.int64)
    past = np.empty(rows.shape[0], dtype=np.int64)
    backs = 0
    pasts = 0
    for i in range(rows.shape[0]):
        a = rows[i]
        for d in range(3):
            position[a, d] += dt * velocity[a, d]
        s = direction * (position[a, axis] - plane)
        if s <= 0.0:
            back[backs] = a
            backs += 1
        elif s > thickness or not _across(position, a, lower, upper, other):
            past[pasts] = a
            pasts += 1
    return back[:backs], past[:pasts]
