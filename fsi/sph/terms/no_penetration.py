"""No-penetration correction for mDBC walls: the idea of DualSPHysics 5.4's
mDBC2 "no penetration" option (`-mdbc_freeslip:nopen`), in our own form.

mDBC gives a wall particle the fluid's density extrapolated from its ghost
node (fsi.sph.terms.mdbc), a smooth field: unlike DBC, whose wall particles
are compressed by continuity as a fluid particle comes close and push it back,
nothing grows locally when a fluid particle is driven between the wall
particles. Under impact it then slips through the first layer, and inside the
wall's lattice the uniform pressure holds it (measured on a 3D dam break
against a box, CaseDambreak's geometry at dp 0.03 m: 70-118 fluid particles
in the walls in each slip mode, against none with DBC).

The correction is kinematic. For fluid particle a and each wall particle k
of the first layer (its ghost offset shorter than FIRST_LAYER_DP: faces and
edges) within REACH_DP of it, with n_k the unit normal from k towards its
ghost node and delta = n_k . (r_a - r_k) / dp a's height over k's layer
(1 dp for fluid at rest on the wall, 0.5 dp on the wall's surface), a is
given the factor

    f_k = clip(2 - 4 delta, 0, 1):  0 on the surface and above it,
                                    1 from a quarter of dp inside it on,

and the integrator (fsi.sph.integrators) removes, axis by axis, the share f
of a's new velocity and of the step's displacement, relative to the wall's
own motion V_k (zero for a fixed wall, whatever velocity mDBC's slip lends
it), that goes against n_k's component on that axis, f the largest over the
k whose normal has that component (an edge's diagonal counts on both of its
axes). Axis by axis, as DualSPHysics decomposes its correction: at a box's
edge the mean of the face and edge normals is a diagonal, and a particle
moving along the other diagonal went through a face (measured at dp 0.03 m
with two-layer walls: one inside the box at 0.48 s).

The rows are geometric: whether a moves in is judged on its new
velocity, which the step's pressure has already changed (a row kept only
for particles approaching at the step's start let fluid creep into the box
under the impact's pressure, at rest at the start of every step).

Walls only, fixed and moving (a paddle): a free body's particles take the
fluid's momentum through the pair forces, which a kinematic stop would not
give them, and an open boundary's buffer is no wall. Fluid on or above a
wall's surface is untouched, so hydrostatics, free slip along a wall and
the impact itself are as before. DualSPHysics starts its
correction at 0.75 dp from the first layer, a quarter dp outside the
surface, and reflects the approach deeper in; here that stopped the
Lobovsky dam break's fluid short of its wall and raised the first impact's
peak from 2.57 rho g H without a correction to 3.37 (free slip, dp 0.01 m;
the experiment's band ends at 2.6), against 2.59 with this one.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fsi.sph.neighbors import clipped_row_range, mark_cells_near, offset_in_cell, row_count, row_offsets
from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)
FIXED = int(ParticleKind.FIXED_BOUNDARY)
MOVING = int(ParticleKind.MOVING_BOUNDARY)
#: fluid-wall pairs closer than this [dp] are checked (the wall particles under a fluid particle
#: at rest are at 1 dp, in the hollow between four of them at 1 dp too)
REACH_DP = 1.25
#: a wall particle whose ghost offset is shorter than this [dp] is of the first layer: 1 dp on a
#: face, sqrt(2) dp on an edge (a deeper layer's is 3 dp and more)
FIRST_LAYER_DP = 1.75
#: the factor's ramp: f = clip(RAMP_START - RAMP_SLOPE delta, 0, 1), delta in dp: from the
#: surface (0.5 dp) to a quarter of dp inside it (module docstring: why not from outside it)
RAMP_START = 2.0
RAMP_SLOPE = 4.0
#: an axis takes the whole of a wall particle's factor where the normal's component along it is at
#: least 1 / AXIS_SHARE: a face's normal, and an edge's diagonal (1 / sqrt 2) on both of its axes
AXIS_SHARE = math.sqrt(2.0)
#: columns of the per-particle constraint (Rates.no_penetration): signed factor per axis, the
#: largest factor, the walls' velocity
COLUMNS = 7


@njit(cache=True)
def _first_layer_grid(kind, ghost_offset, cell_of, cell_count, first_layer2):
    """The first-layer wall particles (fixed or moving, ghost offset
    shorter than FIRST_LAYER_DP) sorted by the grid's cells: starts
    (cell_count + 1,) int32 and members (M,) int32, the particles of cell c
    being members[starts[c]:starts[c + 1]], and counts (cell_count,) int32.
    A fluid particle's scan visits these alone, not the fluid and the deeper
    layers around it."""
    n = kind.shape[0]
    starts = np.zeros(cell_count + 1, dtype=np.int32)
    member = np.zeros(n, dtype=np.bool_)
    total = 0
    for k in range(n):
        if kind[k] != FIXED and kind[k] != MOVING:     # walls only: not a buffer, not a free body
            continue
        g2 = ghost_offset[k, 0] ** 2 + ghost_offset[k, 1] ** 2 + ghost_offset[k, 2] ** 2
        if g2 == 0.0 or g2 >= first_layer2:
            continue
        member[k] = True
        starts[cell_of[k] + 1] += 1
        total += 1
    for c in range(cell_count):
        starts[c + 1] += starts[c]
    members = np.empty(total, dtype=np.int32)
    cursor = starts[:-1].copy()
    for k in range(n):
        if member[k]:
            members[cursor[cell_of[k]]] = k
            cursor[cell_of[k]] += 1
    return starts, members, starts[1:] - starts[:-1]


@njit(cache=True)
def _constrain_one(a, position, velocity, kind, ghost_offset, grid, starts, members, reach, dp, out):
    """Row a of the constraint (module docstring) into out[a]; starts,
    members: _first_layer_grid; reach: the cells on each side within
    REACH_DP."""
    cell_of, origin, cell_size, shape = grid.cell_of, grid.origin, grid.cell_size, grid.shape
    for c in range(COLUMNS):
        out[a, c] = 0.0
    xa = position[a, 0]
    ya = position[a, 1]
    za = position[a, 2]
    inverse_cell_size = 1.0 / cell_size
    radius = REACH_DP * dp
    radius2 = radius * radius
    cell = cell_of[a]
    offset_x, offset_y, offset_z = offset_in_cell(xa, ya, za, origin, inverse_cell_size, shape, cell)
    count = 0
    fx = 0.0
    fy = 0.0
    fz = 0.0
    wx = 0.0
    wy = 0.0
    wz = 0.0
    for row in range(row_count(shape, reach)):
        dy, dz = row_offsets(row, shape, reach)
        start, end = clipped_row_range(starts, shape, cell, offset_x, offset_y, offset_z, dy, dz, reach,
                                       radius * inverse_cell_size)
        for n in range(start, end):
            k = members[n]
            gx = ghost_offset[k, 0]
            gy = ghost_offset[k, 1]
            gz = ghost_offset[k, 2]
            g2 = gx * gx + gy * gy + gz * gz
            rx = xa - position[k, 0]
            ry = ya - position[k, 1]
            rz = za - position[k, 2]
            if rx * rx + ry * ry + rz * rz >= radius2:
                continue
            inverse_g = 1.0 / math.sqrt(g2)
            ux = gx * inverse_g
            uy = gy * inverse_g
            uz = gz * inverse_g
            # the wall's own motion: a fixed wall's velocity is mDBC's slip value, not a motion
            moving = kind[k] != FIXED
            vkx = velocity[k, 0] if moving else 0.0
            vky = velocity[k, 1] if moving else 0.0
            vkz = velocity[k, 2] if moving else 0.0
            height = (rx * ux + ry * uy + rz * uz) / dp
            factor = min(max(RAMP_START - RAMP_SLOPE * height, 0.0), 1.0)
            if factor == 0.0:
                continue
            count += 1
            fx = _keep_larger(fx, factor, ux)
            fy = _keep_larger(fy, factor, uy)
            fz = _keep_larger(fz, factor, uz)
            wx += vkx
            wy += vky
            wz += vkz
    if count == 0:
        return
    out[a, 0] = fx
    out[a, 1] = fy
    out[a, 2] = fz
    out[a, 3] = max(abs(fx), abs(fy), abs(fz))
    out[a, 4] = wx / count
    out[a, 5] = wy / count
    out[a, 6] = wz / count


@njit(cache=True, inline="always")
def _keep_larger(signed_factor, factor, normal_component):
    """The axis's signed factor after wall particle k: k's factor, weighted
    by its normal's share of the axis (1 for a face's normal and an edge's
    diagonal, less for a slanted mesh face's), signed as the normal, where it
    is the larger."""
    weight = min(1.0, abs(normal_component) * AXIS_SHARE)
    candidate = factor * weight
    if candidate <= abs(signed_factor):
        return signed_factor
    return candidate if normal_component > 0.0 else -candidate


def fill_no_penetration(particles, ghost_offset, grid, dp: float, out) -> None:
    """out (N, 7) float32: per fluid particle the factor of each axis (0..1),
    signed as the walls' normal out of them (3), the largest of them, and the
    walls' velocity [m/s] (3) of the constraint; zero rows where none
    applies and for boundary particles. ghost_offset (N, 3) m; particles,
    grid: fsi.sph.groups (the grid in its own cell order). A fluid particle
    with no first-layer wall particle in the cells around its own is
    skipped at one look-up: scanned, the fluid far from the walls took a
    fifth of a DBC step on dambreak3d (medium, 2 threads)."""
    cell_count = grid.cell_start.shape[0] - 1
    starts, members, counts = _first_layer_grid(particles.kind, ghost_offset, grid.cell_of, cell_count,
                                                (FIRST_LAYER_DP * dp) ** 2)
    reach = min(max(1, math.ceil(REACH_DP * dp / grid.cell_size)), int(grid.reach))
    near = np.empty(cell_count, dtype=np.bool_)
    mark_cells_near(counts, grid.shape, reach, near, np.empty(cell_count, dtype=np.bool_),
                    np.empty(cell_count, dtype=np.bool_))
    _fill_rows(particles, ghost_offset, grid, starts, members, near, reach, dp, out)


@njit(cache=True, parallel=True)
def _fill_rows(particles, ghost_offset, grid, starts, members, near, reach, dp, out):
    """fill_no_penetration's rows; near (cells,) bool: a first-layer wall
    particle within `reach` cells."""
    position, velocity, kind, cell_of = particles.position, particles.velocity, particles.kind, grid.cell_of
    for a in prange(position.shape[0]):
        if kind[a] != FLUID or not near[cell_of[a]]:
            for c in range(COLUMNS):
                out[a, c] = 0.0
            continue
        _constrain_one(a, position, velocity, kind, ghost_offset, grid, starts, members, reach, dp, out)


# Numba's cache of a caller is keyed on the caller's own file: the integrators inline this, so after
# editing it touch fsi/sph/integrators.py (or clear __pycache__), or a cached Verlet keeps the old
# body (it did once here, and the runs measured a version that no longer existed)
@njit(cache=True, inline="always")
def constrained(i, constraint, v_new, displacement, dt):
    """Particle i's new velocity and step displacement (3-tuples) with the
    constraint's part of their motion into the walls removed, axis by axis
    (module docstring); motion away from a wall and along it is kept."""
    if constraint[i, 3] == 0.0:
        return v_new, displacement
    vx, vy, vz = v_new
    sx, sy, sz = displacement
    vx, sx = _axis_constrained(constraint[i, 0], constraint[i, 4], vx, sx, dt)
    vy, sy = _axis_constrained(constraint[i, 1], constraint[i, 5], vy, sy, dt)
    vz, sz = _axis_constrained(constraint[i, 2], constraint[i, 6], vz, sz, dt)
    return (vx, vy, vz), (sx, sy, sz)


@njit(cache=True, inline="always")
def _axis_constrained(signed_factor, wall_velocity, velocity, step, dt):
    """One axis: the share |signed_factor| of the velocity and the step
    relative to the wall that go against the wall's normal (its sign)
    removed."""
    if signed_factor == 0.0:
        return velocity, step
    factor = abs(signed_factor)
    relative = velocity - wall_velocity
    if relative * signed_factor < 0.0:
        velocity -= factor * relative
    relative_step = step - dt * wall_velocity
    if relative_step * signed_factor < 0.0:
        step -= factor * relative_step
    return velocity, step

