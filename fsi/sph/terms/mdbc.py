"""Modified Dynamic Boundary Conditions (mDBC), English, Domínguez, Vacondio,
Crespo, Stansby, Lind, Chiapponi & Gómez-Gesteira (2021), Comput. Part.
Mech. 9:1-15.

Plain DBC lets a boundary particle's density grow by continuity as fluid
arrives; a dry wall that gets wet is compressed by about the fluid's
half-space kernel sum, and pushes the fluid off: the DBC gap of about one
smoothing length, and impact pressures far above the flow's. mDBC instead
gives each boundary particle k the fluid density extrapolated to it from its
ghost node g_k, the mirror image of k across the wall surface:

    [ sum V_a W_ga         sum V_a (r_a - r_g)^T W_ga      ] [rho_g      ]   [ sum m_a W_ga      ]
    [ sum V_a grad W_ga    sum V_a grad W_ga (r_a - r_g)^T ] [grad rho_g ] = [ sum m_a grad W_ga ]

(a first-order consistent SPH interpolation over fluid particles a, V_a =
m_a / rho_a), then rho_k = rho_g + (r_k - r_g) . grad rho_g. Where the ghost
node sees too little fluid for the linear fit, the Shepard mean
rho_g = sum m_a W / sum V_a W is used; where it sees none, rho0. As in DBC the
result is kept >= rho0, so that walls never pull on fluid.

Velocity (`mdbc_slip`): with "zero" a fixed wall particle keeps its own
velocity, zero, as in DBC. With "free_slip" it takes the fluid velocity at
its ghost node, the Shepard mean v_g = sum V_a v_a W / sum V_a W, with the
normal part reversed: v_k = v_g - 2 (v_g . n) n, n the unit vector from k to
its ghost. The SPH mean of fluid and wall velocity then has no normal part at
the wall surface (no penetration) and the wall imposes no tangential shear
(free slip). With "no_slip" it takes v_k = 2 v_wall - v_g = -v_g (the
fixed wall at rest; English et al. 2021, Eq. 21): the velocity goes to
zero on the wall surface halfway between k and its ghost, where DBC's zero
wall velocity puts the no-slip point about dp/2 into the wall (a Poiseuille
channel 20 dp wide then runs 11 % fast, fsi.validation.poiseuille). A fluid particle approaching the wall sees twice its normal
speed in the continuity equation, so the wall's resistance builds as the
fluid arrives rather than once it is compressed against the wall: in the
Lobovsky dam break at dp = 5 mm the gauge's first-contact reading went from
4.5 to 1.9 rho g H (docs/validation.md). Moving and body particles keep their
prescribed or rigid-body velocity. That velocity is the boundary condition's
for the fluid: a body's DBC contact with a fixed wall reads the wall as at
rest (fsi.sph.rates), so a body resting on a free-slip floor is not dragged along
by the water passing over it.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fsi.sph.groups import GridArrays, ParticleArrays
from fsi.config import ConfigError, MdbcSlip
from fsi.sph.kernels import gradient_factor, kernel_value
from fsi.sph.neighbors import cell_containing, clipped_row_range, offset_in_cell, row_count, row_offsets
from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)
FIXED = int(ParticleKind.FIXED_BOUNDARY)
#: below this kernel sum at the ghost node (a full support gives 1) the
#: linear fit is ill-posed and the Shepard mean is used
MINIMUM_KERNEL_SUM = 0.5
ZERO_MODE, FREE_SLIP_MODE, NO_SLIP_MODE = 0, 1, 2
#: an open boundary's outlet buffer (fsi.sph.open_boundary): v_k = v_g, the fluid's velocity carried out
EXTRAPOLATE_MODE = 3
BUFFER = int(ParticleKind.BUFFER)
#: boundary particles per task of the fit's parallel loop, which share its work arrays
FIT_CHUNK = 64
SLIP_MODES = {MdbcSlip.ZERO: ZERO_MODE, MdbcSlip.FREE_SLIP: FREE_SLIP_MODE, MdbcSlip.NO_SLIP: NO_SLIP_MODE}


@njit(cache=True, inline="always")
def _solve4(matrix, rhs):
    """Gaussian elimination with partial pivoting on a 4x4 system, in place;
    returns False where it is singular."""
    for column in range(4):
        pivot = column
        for row in range(column + 1, 4):
            if abs(matrix[row, column]) > abs(matrix[pivot, column]):
                pivot = row
        if abs(matrix[pivot, column]) < 1e-12:
            return False
        if pivot != column:
            for k in range(4):
                matrix[column, k], matrix[pivot, k] = matrix[pivot, k], matrix[column, k]
            rhs[column], rhs[pivot] = rhs[pivot], rhs[column]
        for row in range(column + 1, 4):
            factor = matrix[row, column] / matrix[column, column]
            for k in range(column, 4):
                matrix[row, k] -= factor * matrix[column, k]
            rhs[row] -= factor * rhs[column]
    for row in range(3, -1, -1):
        total = rhs[row]
        for k in range(row + 1, 4):
            total -= matrix[row, k] * rhs[k]
        rhs[row] = total / matrix[row, row]
    return True


@njit(cache=True, parallel=True, fastmath=True)
def mdbc_boundary_density(particles, ghost_offset, grid, constants, dim, slip_mode):
    """Overwrite the density of every boundary particle that has a ghost node,
    and with slip_mode FREE_SLIP_MODE or NO_SLIP_MODE the velocity of the
    fixed ones (module docstring).
    ghost_offset (N, 3) m; particles, grid and constants: fsi.sph.groups."""
    # no slip: the fit's right-hand sides for each velocity component, sum V_a v_a (W, grad W)
    fit_velocity = slip_mode == NO_SLIP_MODE or slip_mode == EXTRAPOLATE_MODE
    count = particles.position.shape[0]
    # the scalars the fit takes (a parallel loop cannot take the constants' gravity tuple)
    kernel = (constants.h, constants.alpha_d, constants.kernel_id, constants.rho0)
    # the work arrays once per chunk of particles, not once per particle (four allocations a
    # particle were a large part of the fit's cost)
    for chunk in prange((count + FIT_CHUNK - 1) // FIT_CHUNK):
        matrix = np.empty((4, 4))
        fitted = np.empty((4, 4))
        rhs = np.empty(4)
        velocity_rhs = np.empty((3 if fit_velocity else 0, 4))
        solved = np.empty(4)
        ghost_velocity = np.empty(3)
        for k in range(chunk * FIT_CHUNK, min(count, (chunk + 1) * FIT_CHUNK)):
            _fit_one(k, particles, ghost_offset, grid, kernel, dim, slip_mode,
                     (matrix, fitted, rhs, velocity_rhs, solved, ghost_velocity))


# not inline: inlined into the parallel loop above, Numba 0.68 made the free-slip sums vx, vy, vz
# zero (tests/test_mdbc.py caught it)
@njit(cache=True, fastmath=True)
def _fit_one(k, particles, ghost_offset, grid, kernel, dim, slip_mode, work):
    """Boundary particle k's density (and velocity) from the fit at its ghost
    node, into density[k] (velocity[k]); kernel: (h, alpha_d, kernel_id,
    rho0); work: the chunk's arrays."""
    position, velocity, density, mass, kind = (particles.position, particles.velocity, particles.density,
                                               particles.mass, particles.kind)
    cell_start, order, origin, cell_size, shape, reach, wet = (grid.cell_start, grid.order, grid.origin,
                                                               grid.cell_size, grid.shape, grid.reach, grid.wet)
    h, alpha_d, kernel_id, rho0 = kernel
    support2 = 4.0 * h * h
    inverse_cell_size = 1.0 / cell_size
    radius_cells = 2.0 * h * inverse_cell_size
    fit_velocity = slip_mode == NO_SLIP_MODE or slip_mode == EXTRAPOLATE_MODE
    matrix, fitted, rhs, velocity_rhs, solved, ghost_velocity = work
    if kind[k] == FLUID:
        return
    gx = ghost_offset[k, 0]
    gy = ghost_offset[k, 1]
    gz = ghost_offset[k, 2]
    if gx == 0.0 and gy == 0.0 and gz == 0.0:
        return
    ghost_x = position[k, 0] + gx
    ghost_y = position[k, 1] + gy
    ghost_z = position[k, 2] + gz
    cell = cell_containing(ghost_x, ghost_y, ghost_z, origin, cell_size, shape)
    # a particle deeper than the support below the wall's surface (half its ghost offset) has no
    # fluid within its support unless the fluid is inside the surface, where the kernel at 2h
    # weighs nothing: the fourth of four layers in 3D at h = 1.73 dp (3.5 dp deep, 2h = 3.46 dp)
    deeper_than_support = gx * gx + gy * gy + gz * gz >= 16.0 * h * h
    if deeper_than_support or not wet[cell]:
        # no fluid in the cells the search would visit: what it would find, at once (rho0, and
        # zero velocity where the wall takes the fluid's)
        density[k] = rho0
        if slip_mode != ZERO_MODE and (kind[k] == FIXED or kind[k] == BUFFER):
            velocity[k, 0] = 0.0
            velocity[k, 1] = 0.0
            velocity[k, 2] = 0.0
        return
    offset_x, offset_y, offset_z = offset_in_cell(ghost_x, ghost_y, ghost_z, origin, inverse_cell_size, shape, cell)
    # the fit's unknowns are scaled by h so that the matrix is O(1)
    matrix[:, :] = 0.0
    rhs[:] = 0.0
    velocity_rhs[:, :] = 0.0
    vx = 0.0              # sum V_a v_a W, for free slip and no slip
    vy = 0.0
    vz = 0.0
    for row in range(row_count(shape, reach)):
        dy, dz = row_offsets(row, shape, reach)
        start, end = clipped_row_range(cell_start, shape, cell, offset_x, offset_y, offset_z,
                                       dy, dz, reach, radius_cells)
        for n in range(start, end):
            a = order[n]
            if kind[a] != FLUID:
                continue
            # r_a - r_g, scaled by 1/h
            sx = position[a, 0] - ghost_x
            sy = position[a, 1] - ghost_y
            sz = position[a, 2] - ghost_z
            r2 = sx * sx + sy * sy + sz * sz
            if r2 >= support2:
                continue
            r = math.sqrt(r2)
            w = kernel_value(r / h, alpha_d, kernel_id)
            # grad_g W(r_g - r_a) = F (r_g - r_a) = -F s, scaled by h
            f = -gradient_factor(r, h, alpha_d, kernel_id) * h if r > 0.0 else 0.0
            m_a = float(mass[a])           # single-precision state, double sums
            volume = m_a / density[a]
            s = (sx / h, sy / h, sz / h)
            grad = (f * sx, f * sy, f * sz)
            matrix[0, 0] += volume * w
            rhs[0] += m_a * w
            if slip_mode != ZERO_MODE:
                vx += volume * w * velocity[a, 0]
                vy += volume * w * velocity[a, 1]
                vz += volume * w * velocity[a, 2]
            if fit_velocity:
                for c in range(3):
                    v_a = volume * velocity[a, c]
                    velocity_rhs[c, 0] += v_a * w
                    for i in range(3):
                        velocity_rhs[c, i + 1] += v_a * grad[i]
            for i in range(3):
                matrix[0, i + 1] += volume * s[i] * w
                matrix[i + 1, 0] += volume * grad[i]
                rhs[i + 1] += m_a * grad[i]
                for j in range(3):
                    matrix[i + 1, j + 1] += volume * grad[i] * s[j]
    kernel_sum = matrix[0, 0]
    if kernel_sum <= 0.0:
        extrapolated = rho0
    else:
        shepard = rhs[0] / kernel_sum
        extrapolated = shepard
        if kernel_sum >= MINIMUM_KERNEL_SUM:
            if dim == 2:
                # y is not a direction in 2D: pin its gradient to zero
                for i in range(4):
                    matrix[2, i] = 0.0
                    matrix[i, 2] = 0.0
                matrix[2, 2] = 1.0
                rhs[2] = 0.0
            fitted[:, :] = matrix        # _solve4 works in place; no slip solves it again
            if _solve4(matrix, rhs):
                # rho_k = rho_g + (r_k - r_g) . grad rho_g, with r_k - r_g = -offset
                extrapolated = rhs[0] - (gx * rhs[1] + gy * rhs[2] + gz * rhs[3]) / h
                # a fit far from the local mean is noise, not a gradient
                if not (0.5 * shepard < extrapolated < 1.5 * shepard):
                    extrapolated = shepard
    density[k] = max(extrapolated, rho0)
    if slip_mode != ZERO_MODE and (kind[k] == FIXED or kind[k] == BUFFER):
        if kernel_sum > 0.0:          # the Shepard mean at the ghost node (zero where no fluid is)
            vx /= kernel_sum
            vy /= kernel_sum
            vz /= kernel_sum
        if fit_velocity:
            # v_g by the same first-order fit as the density where it is well posed (the
            # Shepard mean of a one-sided support overstates the velocity a wall shears),
            # then no slip: v_k = 2 v_wall - v_g with the wall at rest, zero on the surface,
            # halfway; an outlet buffer: v_k = v_g
            ghost_velocity[0] = vx
            ghost_velocity[1] = vy
            ghost_velocity[2] = vz
            if kernel_sum >= MINIMUM_KERNEL_SUM:
                for c in range(3 if dim == 3 else 2):
                    component = 2 if (dim == 2 and c == 1) else c
                    solved[:] = velocity_rhs[component]
                    if dim == 2:
                        solved[2] = 0.0
                    matrix[:, :] = fitted
                    if _solve4(matrix, solved):
                        ghost_velocity[component] = solved[0]
            sign = -1.0 if slip_mode == NO_SLIP_MODE else 1.0
            velocity[k, 0] = sign * ghost_velocity[0]
            velocity[k, 1] = sign * ghost_velocity[1]
            velocity[k, 2] = sign * ghost_velocity[2]
            return
        # v_k = v_g - 2 (v_g . n) n, with n = offset / |offset|
        twice_normal = 2.0 * (vx * gx + vy * gy + vz * gz) / (gx * gx + gy * gy + gz * gz)
        velocity[k, 0] = vx - twice_normal * gx
        velocity[k, 1] = vy - twice_normal * gy
        velocity[k, 2] = vz - twice_normal * gz


def apply_mdbc(state, cells, constants, dim: int, slip: MdbcSlip = MdbcSlip.ZERO) -> None:
    if len(state.ghost_offset) != state.count:
        raise ConfigError("mDBC walls need ghost nodes, and this case was built without them: "
                          "build it with wall_treatment='mdbc' instead of changing the scheme afterwards")
    mdbc_boundary_density(ParticleArrays.of(state), state.ghost_offset, GridArrays.of(cells), constants, dim,
                          SLIP_MODES[MdbcSlip(slip)])


def extrapolate_from_fluid(state, cells, constants, dim: int, ghost_offset) -> None:
    """Density and velocity of the buffer particles with a nonzero row of
    ghost_offset ((N, 3) m), by the fit at their mirror points with v_k = v_g
    (an open boundary's outlet, fsi.sph.open_boundary)."""
    mdbc_boundary_density(ParticleArrays.of(state), ghost_offset, GridArrays.of(cells), constants, dim,
                          EXTRAPOLATE_MODE)
