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

from fsi.sph.groups import GridArrays, ListedPairs, ParticleArrays
from fsi.config import ConfigError, MdbcSlip
from fsi.sph.kernels import gradient_factor, kernel_value
from fsi.sph.neighbors import cell_containing, fluid_near_point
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
#: no list of the fluid around the ghost nodes: every fit scans its node's cells
NO_LIST = ListedPairs(np.zeros(0, dtype=np.int32), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int32))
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
def mdbc_boundary_density(particles, ghost_offset, grid, fluid_count, listed, constants, dim, slip_mode):
    """Overwrite the density of every boundary particle that has a ghost node,
    and with slip_mode FREE_SLIP_MODE or NO_SLIP_MODE the velocity of the
    fixed ones (module docstring).
    ghost_offset (N, 3) m; fluid_count (cells,) int32, the grid's fluid
    particles per cell (CellList.fluid_count); listed: the fluid around
    each ghost node (fsi.sph.ghost_list.GhostList's rows; a row counted
    below 0, or empty arrays for all, scans the node's cells); particles,
    grid and constants: fsi.sph.groups."""
    # no slip: the fit's right-hand sides for each velocity component, sum V_a v_a (W, grad W)
    fit_velocity = slip_mode == NO_SLIP_MODE or slip_mode == EXTRAPOLATE_MODE
    count = particles.position.shape[0]
    # the scalars the fit takes (a parallel loop cannot take the constants' gravity tuple)
    kernel = (constants.h, constants.alpha_d, constants.kernel_id, constants.rho0)
    # first the particles whose ghost node sees no fluid, set at once; then the fit over the
    # others alone, in equal shares: the wet walls are few and gathered in the cell order (under
    # the water), and shares of the whole order gave one thread most of them
    to_fit = np.zeros(count, dtype=np.bool_)
    kind = particles.kind
    for k in prange(count):
        # the fluid, most particles, tested here: a call with the particle and grid groups took
        # about 50 ns a particle, 1 ms of the 1.5 ms fit on the 2D bench dam break
        if kind[k] != FLUID:
            to_fit[k] = _needs_fit(k, particles, ghost_offset, grid, kernel, slip_mode)
    rows = np.nonzero(to_fit)[0]
    # room for every fluid particle of the cells a scan visits
    span = 2 * grid.reach + 1
    capacity = int(fluid_count.max()) * span * span * (span if grid.shape[1] > 1 else 1) if len(rows) else 0
    for chunk in prange((len(rows) + FIT_CHUNK - 1) // FIT_CHUNK):
        # the work arrays once per chunk of particles, not once per particle (four allocations a
        # particle were a large part of the fit's cost)
        matrix = np.empty((4, 4))
        fitted = np.empty((4, 4))
        rhs = np.empty(4)
        velocity_rhs = np.empty((3 if fit_velocity else 0, 4))
        solved = np.empty(4)
        ghost_velocity = np.empty(3)
        scanned = np.empty(capacity, dtype=np.int32)
        for i in range(chunk * FIT_CHUNK, min(len(rows), (chunk + 1) * FIT_CHUNK)):
            k = rows[i]
            if listed.counts.shape[0] and listed.counts[k] >= 0:
                start = listed.row_start[k]
                fluid = listed.partners[start:start + listed.counts[k]]
            else:
                found = fluid_near_point(particles.position[k, 0] + ghost_offset[k, 0],
                                         particles.position[k, 1] + ghost_offset[k, 1],
                                         particles.position[k, 2] + ghost_offset[k, 2], 2.0 * kernel[0],
                                         grid.reach, particles.position, particles.kind, grid, fluid_count,
                                         scanned, 0, True)
                fluid = scanned[:found]
            _fit_one(k, fluid, particles, ghost_offset, kernel, dim, slip_mode,
                     (matrix, fitted, rhs, velocity_rhs, solved, ghost_velocity))


# inlined by fsi.sph.ghost_list too, whose Numba cache does not see an edit here: touch that file
@njit(cache=True, inline="always")
def deeper_than_support(gx, gy, gz, h):
    """Whether a boundary particle with ghost offset (gx, gy, gz) [m] lies
    deeper than the support 2h below the wall's surface (half its offset):
    then no fluid is within its support unless the fluid is inside the
    surface, where the kernel at 2h weighs nothing, and it is not fitted
    (the fourth of four layers in 3D at h = 1.73 dp: 3.5 dp deep, 2h =
    3.46 dp)."""
    return gx * gx + gy * gy + gz * gz >= 16.0 * h * h


@njit(cache=True)
def _needs_fit(k, particles, ghost_offset, grid, kernel, slip_mode):
    """Whether boundary particle k's ghost node can see fluid; where it cannot
    (no ghost node: plain DBC, left alone; its cell dry; deeper than the
    support) what the fit would find is set at once: rho0, and zero velocity
    where the wall takes the fluid's."""
    kind = particles.kind
    if kind[k] == FLUID:
        return False
    gx = ghost_offset[k, 0]
    gy = ghost_offset[k, 1]
    gz = ghost_offset[k, 2]
    if gx == 0.0 and gy == 0.0 and gz == 0.0:
        return False
    h, rho0 = kernel[0], kernel[3]
    position = particles.position
    cell = cell_containing(position[k, 0] + gx, position[k, 1] + gy, position[k, 2] + gz, grid.origin,
                           grid.cell_size, grid.shape)
    if not deeper_than_support(gx, gy, gz, h) and grid.wet[cell]:
        return True
    particles.density[k] = rho0
    if slip_mode != ZERO_MODE and (kind[k] == FIXED or kind[k] == BUFFER):
        particles.velocity[k, 0] = 0.0
        particles.velocity[k, 1] = 0.0
        particles.velocity[k, 2] = 0.0
    return False


# not inline: inlined into the parallel loop above, Numba 0.68 made the free-slip sums vx, vy, vz
# zero (tests/test_mdbc.py caught it)
@njit(cache=True, fastmath=True)
def _fit_one(k, fluid, particles, ghost_offset, kernel, dim, slip_mode, work):
    """Boundary particle k's density (and velocity) from the fit at its ghost
    node (one that _needs_fit) over the fluid particles `fluid` (indices;
    those beyond the support are skipped), into density[k] (velocity[k]);
    kernel: (h, alpha_d, kernel_id, rho0); work: the chunk's arrays."""
    position, velocity, density, mass, kind = (particles.position, particles.velocity, particles.density,
                                               particles.mass, particles.kind)
    h, alpha_d, kernel_id, rho0 = kernel
    support2 = 4.0 * h * h
    inverse_h = 1.0 / h
    fit_velocity = slip_mode == NO_SLIP_MODE or slip_mode == EXTRAPOLATE_MODE
    matrix, fitted, rhs, velocity_rhs, solved, ghost_velocity = work
    gx = ghost_offset[k, 0]
    gy = ghost_offset[k, 1]
    gz = ghost_offset[k, 2]
    ghost_x = position[k, 0] + gx
    ghost_y = position[k, 1] + gy
    ghost_z = position[k, 2] + gz
    # the sums in scalars, which stay in registers (summed into the work arrays, every pair loaded
    # and stored them): the kernel sum, the first moments sum V s W and sum V grad W, the second
    # sum V grad W s^T (symmetric: grad W is along s), the right-hand sides sum m W and
    # sum m grad W; s = (r_a - r_g) / h, grad W scaled by h
    w_sum = 0.0
    sw_x = 0.0
    sw_y = 0.0
    sw_z = 0.0
    g_x = 0.0
    g_y = 0.0
    g_z = 0.0
    gs_xx = 0.0
    gs_xy = 0.0
    gs_xz = 0.0
    gs_yy = 0.0
    gs_yz = 0.0
    gs_zz = 0.0
    mass_w = 0.0
    mass_gx = 0.0
    mass_gy = 0.0
    mass_gz = 0.0
    velocity_rhs[:, :] = 0.0
    vx = 0.0              # sum V_a v_a W, for free slip and no slip
    vy = 0.0
    vz = 0.0
    for i in range(fluid.shape[0]):
        a = fluid[i]
        if kind[a] != FLUID:             # the list holds its build's fluid: a kind may have changed since
            continue
        rx = position[a, 0] - ghost_x
        ry = position[a, 1] - ghost_y
        rz = position[a, 2] - ghost_z
        r2 = rx * rx + ry * ry + rz * rz
        if r2 >= support2:
            continue
        r = math.sqrt(r2)
        w = kernel_value(r * inverse_h, alpha_d, kernel_id)
        # grad_g W(r_g - r_a) = F (r_g - r_a) = -F (r_a - r_g), scaled by h
        f = -gradient_factor(r, h, alpha_d, kernel_id) * h if r > 0.0 else 0.0
        m_a = float(mass[a])           # single-precision state, double sums
        volume = m_a / density[a]
        sx = rx * inverse_h
        sy = ry * inverse_h
        sz = rz * inverse_h
        grad_x = f * rx
        grad_y = f * ry
        grad_z = f * rz
        vw = volume * w
        w_sum += vw
        mass_w += m_a * w
        if slip_mode != ZERO_MODE:
            vx += vw * velocity[a, 0]
            vy += vw * velocity[a, 1]
            vz += vw * velocity[a, 2]
        if fit_velocity:
            for axis in range(3):
                v_a = volume * velocity[a, axis]
                velocity_rhs[axis, 0] += v_a * w
                velocity_rhs[axis, 1] += v_a * grad_x
                velocity_rhs[axis, 2] += v_a * grad_y
                velocity_rhs[axis, 3] += v_a * grad_z
        sw_x += vw * sx
        sw_y += vw * sy
        sw_z += vw * sz
        g_x += volume * grad_x
        g_y += volume * grad_y
        g_z += volume * grad_z
        mass_gx += m_a * grad_x
        mass_gy += m_a * grad_y
        mass_gz += m_a * grad_z
        vgx = volume * grad_x
        vgy = volume * grad_y
        gs_xx += vgx * sx
        gs_xy += vgx * sy
        gs_xz += vgx * sz
        gs_yy += vgy * sy
        gs_yz += vgy * sz
        gs_zz += volume * grad_z * sz
    matrix[0, 0] = w_sum
    matrix[0, 1] = sw_x
    matrix[0, 2] = sw_y
    matrix[0, 3] = sw_z
    matrix[1, 0] = g_x
    matrix[2, 0] = g_y
    matrix[3, 0] = g_z
    matrix[1, 1] = gs_xx
    matrix[1, 2] = matrix[2, 1] = gs_xy
    matrix[1, 3] = matrix[3, 1] = gs_xz
    matrix[2, 2] = gs_yy
    matrix[2, 3] = matrix[3, 2] = gs_yz
    matrix[3, 3] = gs_zz
    rhs[0] = mass_w
    rhs[1] = mass_gx
    rhs[2] = mass_gy
    rhs[3] = mass_gz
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


def apply_mdbc(state, cells, constants, dim: int, slip: MdbcSlip = MdbcSlip.ZERO, ghost_rows=None) -> None:
    """ghost_rows: the fluid around each fixed wall's ghost node (fsi.sph.ghost_list), or None: scanned."""
    if len(state.ghost_offset) != state.count:
        raise ConfigError("mDBC walls need ghost nodes, and this case was built without them: "
                          "build it with wall_treatment='mdbc' instead of changing the scheme afterwards")
    mdbc_boundary_density(ParticleArrays.of(state), state.ghost_offset, GridArrays.of(cells), cells.fluid_count,
                          NO_LIST if ghost_rows is None else ghost_rows, constants, dim, SLIP_MODES[MdbcSlip(slip)])


def extrapolate_from_fluid(state, cells, constants, dim: int, ghost_offset) -> None:
    """Density and velocity of the buffer particles with a nonzero row of
    ghost_offset ((N, 3) m), by the fit at their mirror points with v_k = v_g
    (an open boundary's outlet, fsi.sph.open_boundary)."""
    mdbc_boundary_density(ParticleArrays.of(state), ghost_offset, GridArrays.of(cells), cells.fluid_count,
                          NO_LIST, constants, dim, EXTRAPOLATE_MODE)
