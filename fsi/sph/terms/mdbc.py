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
from fsi.sph.kernels import kernel_and_gradient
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
def mdbc_boundary_density(particles, ghost_offset, grid, fluid_count, ghost_rows, constants, dim, slip_mode):
    """Overwrite the density of every boundary particle that has a ghost node,
    and with slip_mode FREE_SLIP_MODE or NO_SLIP_MODE the velocity of the
    fixed ones (module docstring).
    ghost_offset (N, 3) m; fluid_count (cells,) int32, the grid's fluid
    particles per cell (CellList.fluid_count); ghost_rows: the fluid around
    each fixed wall's ghost node and the rows to fit
    (fsi.sph.groups.GhostRows), or None: every boundary particle tested
    and its node's cells scanned; particles, grid and constants:
    fsi.sph.groups."""
    # the scalars the fit takes (a parallel loop cannot take the constants' gravity tuple)
    kernel = (constants.h, constants.alpha_d, constants.kernel_id, constants.rho0)
    if ghost_rows is None:
        rows = _rows_to_fit(particles, ghost_offset, grid, kernel, slip_mode)
    else:
        rows = _listed_rows_to_fit(particles, ghost_offset, grid, ghost_rows, kernel, slip_mode)
    # room for every fluid particle of the cells a scan visits
    span = 2 * grid.reach + 1
    capacity = int(fluid_count.max()) * span * span * (span if grid.shape[1] > 1 else 1) if len(rows) else 0
    velocity = particles.velocity
    for chunk in prange((len(rows) + FIT_CHUNK - 1) // FIT_CHUNK):
        # the work arrays once per chunk of particles, not once per particle (four allocations a
        # particle were a large part of the fit's cost)
        matrix = np.empty((4, 4))
        fitted = np.empty((4, 4))
        rhs = np.empty(4)
        velocity_rhs = np.empty((3, 4))
        solved = np.empty(4)
        ghost_velocity = np.empty(3)
        scanned = np.empty(capacity, dtype=np.int32)
        work = (matrix, fitted, rhs, velocity_rhs, solved, ghost_velocity)
        for i in range(chunk * FIT_CHUNK, min(len(rows), (chunk + 1) * FIT_CHUNK)):
            k = rows[i]
            fluid = scanned[:0]
            scan = True
            if ghost_rows is not None:              # compiled without this where there is no list
                if ghost_rows.counts[k] >= 0:
                    start = ghost_rows.row_start[k]
                    fluid = ghost_rows.partners[start:start + ghost_rows.counts[k]]
                    scan = False
            if scan:
                found = fluid_near_point(particles.position[k, 0] + ghost_offset[k, 0],
                                         particles.position[k, 1] + ghost_offset[k, 1],
                                         particles.position[k, 2] + ghost_offset[k, 2], 2.0 * kernel[0],
                                         grid.reach, particles.position, particles.kind, grid, fluid_count,
                                         scanned, 0, True)
                fluid = scanned[:found]
            # a velocity sum only where the slip mode reads it: None compiles the fit without it
            # (the sums of the fluid's velocity were an eighth of the zero-velocity fit)
            if slip_mode == ZERO_MODE:
                _fit_one(k, fluid, particles, ghost_offset, kernel, dim, slip_mode, work, None, None)
            elif slip_mode == FREE_SLIP_MODE:
                _fit_one(k, fluid, particles, ghost_offset, kernel, dim, slip_mode, work, velocity, None)
            else:
                _fit_one(k, fluid, particles, ghost_offset, kernel, dim, slip_mode, work, velocity, velocity)


@njit(cache=True, parallel=True)
def _rows_to_fit(particles, ghost_offset, grid, kernel, slip_mode):
    """The boundary rows whose ghost node can see fluid, found over every
    particle (_needs_fit, which sets the others at once); in rising order."""
    count = particles.position.shape[0]
    to_fit = np.zeros(count, dtype=np.bool_)
    kind = particles.kind
    for k in prange(count):
        # the fluid, most particles, tested here: a call with the particle and grid groups took
        # about 50 ns a particle, 1 ms of the 1.5 ms fit on the 2D bench dam break
        if kind[k] != FLUID:
            to_fit[k] = _needs_fit(k, particles, ghost_offset, grid, kernel, slip_mode)
    return np.nonzero(to_fit)[0]


@njit(cache=True, parallel=True)
def _listed_rows_to_fit(particles, ghost_offset, grid, ghost_rows, kernel, slip_mode):
    """The rows to fit where a ghost list gives them: its rows with fluid
    in them, then the other boundary rows that _needs_fit finds wet; its
    empty rows set at once to what a fit over no fluid gives (rho0, zero
    velocity where the wall takes the fluid's). The fit's shares between
    threads are equal: the wet walls are few and gathered in the cell
    order (under the water), and shares of the whole order gave one thread
    most of them."""
    dry = ghost_rows.dry
    for i in prange(dry.shape[0]):
        _set_dry(dry[i], particles, kernel[3], slip_mode)
    tested = ghost_rows.tested
    to_fit = np.zeros(tested.shape[0], dtype=np.bool_)
    for i in prange(tested.shape[0]):
        to_fit[i] = _needs_fit(tested[i], particles, ghost_offset, grid, kernel, slip_mode)
    fitted = ghost_rows.fitted
    rows = np.empty(fitted.shape[0] + int(to_fit.sum()), dtype=np.int64)
    rows[:fitted.shape[0]] = fitted
    rows[fitted.shape[0]:] = tested[to_fit]
    return rows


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
    _set_dry(k, particles, rho0, slip_mode)
    return False


# not inline: inlined into _listed_rows_to_fit's parallel loop, the 2D zero-velocity fit over the
# list no longer equalled the scan's under Numba 0.68 (tests/test_ghost_list.py caught it)
@njit(cache=True)
def _set_dry(k, particles, rho0, slip_mode):
    """What the fit over no fluid gives boundary particle k: rho0, and zero
    velocity where the wall takes the fluid's."""
    kind = particles.kind
    particles.density[k] = rho0
    if slip_mode != ZERO_MODE and (kind[k] == FIXED or kind[k] == BUFFER):
        particles.velocity[k, 0] = 0.0
        particles.velocity[k, 1] = 0.0
        particles.velocity[k, 2] = 0.0


# not inline: inlined into the parallel loop above, Numba 0.68 made the free-slip sums vx, vy, vz
# zero (tests/test_mdbc.py caught it). NumPy's error model: under Python's, each division by a
# fluid particle's density carries a zero test that raises, and LLVM did not vectorise the loop
# over the fluid (on dambreak3d medium the fit took 19-20 ms a step at 2 threads, 12 ms with it)
@njit(cache=True, fastmath=True, error_model="numpy")
def _fit_one(k, fluid, particles, ghost_offset, kernel, dim, slip_mode, work, shear_velocity, fitted_velocity):
    """Boundary particle k's density (and velocity) from the fit at its ghost
    node (one that _needs_fit) over the fluid particles `fluid` (indices;
    those beyond the support are skipped), into density[k] (velocity[k]);
    kernel: (h, alpha_d, kernel_id, rho0); work: the chunk's arrays.
    shear_velocity: the fluid's velocity (N, 3) m/s where the wall takes
    the Shepard mean of it (free and no slip), None where it keeps its own;
    fitted_velocity: the same array where the wall takes the fitted
    velocity (no slip, an outlet), None otherwise."""
    position, velocity, density, mass, kind = (particles.position, particles.velocity, particles.density,
                                               particles.mass, particles.kind)
    h, alpha_d, kernel_id, rho0 = kernel
    support2 = 4.0 * h * h
    inverse_h = 1.0 / h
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
    vx = 0.0              # sum V_a v_a W, for free slip and no slip
    vy = 0.0
    vz = 0.0
    # sum V_a v_a grad W per velocity component, for the fitted velocity
    vx_gx = 0.0
    vx_gy = 0.0
    vx_gz = 0.0
    vy_gx = 0.0
    vy_gy = 0.0
    vy_gz = 0.0
    vz_gx = 0.0
    vz_gy = 0.0
    vz_gz = 0.0
    # every index is a fluid particle's: a scan finds fluid alone, and a ghost list is built of its
    # fluid and used only where no kind changes between builds (a test of the kind here was a
    # fifth of the loop: fsi.sph.ghost_list)
    for i in range(fluid.shape[0]):
        a = fluid[i]
        rx = position[a, 0] - ghost_x
        ry = position[a, 1] - ghost_y
        rz = position[a, 2] - ghost_z
        r2 = rx * rx + ry * ry + rz * rz
        if r2 >= support2:
            continue
        r = math.sqrt(r2)
        w, factor = kernel_and_gradient(r, inverse_h, alpha_d, kernel_id)
        # grad_g W(r_g - r_a) = F (r_g - r_a) = -F (r_a - r_g), scaled by h (F is finite at r = 0)
        f = -factor * h
        m_a = float(mass[a])           # single-precision state, double sums
        volume = m_a / density[a]
        grad_x = f * rx
        grad_y = f * ry
        grad_z = f * rz
        vw = volume * w
        vgx = volume * grad_x             # V grad W, the matrix's first column and its second moments' rows
        vgy = volume * grad_y
        vgz = volume * grad_z
        w_sum += vw
        mass_w += m_a * w
        if shear_velocity is not None:
            vx += vw * shear_velocity[a, 0]
            vy += vw * shear_velocity[a, 1]
            vz += vw * shear_velocity[a, 2]
        if fitted_velocity is not None:
            u = fitted_velocity[a, 0]
            vx_gx += u * vgx
            vx_gy += u * vgy
            vx_gz += u * vgz
            u = fitted_velocity[a, 1]
            vy_gx += u * vgx
            vy_gy += u * vgy
            vy_gz += u * vgz
            u = fitted_velocity[a, 2]
            vz_gx += u * vgx
            vz_gy += u * vgy
            vz_gz += u * vgz
        sw_x += vw * rx
        sw_y += vw * ry
        sw_z += vw * rz
        g_x += vgx
        g_y += vgy
        g_z += vgz
        mass_gx += m_a * grad_x
        mass_gy += m_a * grad_y
        mass_gz += m_a * grad_z
        gs_xx += vgx * rx
        gs_xy += vgx * ry
        gs_xz += vgx * rz
        gs_yy += vgy * ry
        gs_yz += vgy * rz
        gs_zz += vgz * rz
    # the moments of r_a - r_g summed in m, scaled to s here, once
    matrix[0, 0] = w_sum
    matrix[0, 1] = sw_x * inverse_h
    matrix[0, 2] = sw_y * inverse_h
    matrix[0, 3] = sw_z * inverse_h
    matrix[1, 0] = g_x
    matrix[2, 0] = g_y
    matrix[3, 0] = g_z
    matrix[1, 1] = gs_xx * inverse_h
    matrix[1, 2] = matrix[2, 1] = gs_xy * inverse_h
    matrix[1, 3] = matrix[3, 1] = gs_xz * inverse_h
    matrix[2, 2] = gs_yy * inverse_h
    matrix[2, 3] = matrix[3, 2] = gs_yz * inverse_h
    matrix[3, 3] = gs_zz * inverse_h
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
    if shear_velocity is None or not (kind[k] == FIXED or kind[k] == BUFFER):
        return
    # the velocity sums' right-hand sides: sum V_a v_a W (the Shepard mean's numerator) and sum V_a v_a grad W
    velocity_rhs[0, 0] = vx
    velocity_rhs[1, 0] = vy
    velocity_rhs[2, 0] = vz
    if kernel_sum > 0.0:          # the Shepard mean at the ghost node (zero where no fluid is)
        vx /= kernel_sum
        vy /= kernel_sum
        vz /= kernel_sum
    if fitted_velocity is not None:
        velocity_rhs[0, 1] = vx_gx
        velocity_rhs[0, 2] = vx_gy
        velocity_rhs[0, 3] = vx_gz
        velocity_rhs[1, 1] = vy_gx
        velocity_rhs[1, 2] = vy_gy
        velocity_rhs[1, 3] = vy_gz
        velocity_rhs[2, 1] = vz_gx
        velocity_rhs[2, 2] = vz_gy
        velocity_rhs[2, 3] = vz_gz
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
                          ghost_rows, constants, dim, SLIP_MODES[MdbcSlip(slip)])


def extrapolate_from_fluid(state, cells, constants, dim: int, ghost_offset) -> None:
    """Density and velocity of the buffer particles with a nonzero row of
    ghost_offset ((N, 3) m), by the fit at their mirror points with v_k = v_g
    (an open boundary's outlet, fsi.sph.open_boundary)."""
    mdbc_boundary_density(ParticleArrays.of(state), ghost_offset, GridArrays.of(cells), cells.fluid_count,
                          None, constants, dim, EXTRAPOLATE_MODE)
