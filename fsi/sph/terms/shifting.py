"""Fickian particle shifting, Lind, Xu, Stansby & Rogers (2012), J. Comput.
Phys. 231:1499-1523, in the weakly compressible form DualSPHysics uses
(Skillen et al. 2013; Crespo et al. 2015, Comput. Phys. Commun. 187:204-216):

    delta r_a = -A h |v_a| dt grad C_a,   grad C_a = sum_b (m_b / rho_b) grad_a W_ab,

summed over all neighbours (fluid and boundary), A about 2 (Skillen et al.
give 1 to 6). Particles drift down the gradient of their own concentration,
from where they crowd towards where they are sparse. That is what holds the
particle distribution regular where the flow stretches it: in the
low-pressure wake of a body, where pairs of particles otherwise close up
(the pairing that the tensile correction does not hold), and at stagnation
points.

The wall particles are counted in grad C, so that a fluid particle beside a
wall sees a full neighbourhood and is not drawn into the wall.

At the free surface the kernel is cut off and grad C points into the fluid;
shifting along it would spray the surface particles off. They are found by
the divergence of position,

    div r_a = -sum_b (m_b / rho_b) (r_a - r_b) . grad_a W_ab,

which is about `dim` inside the fluid and falls at the surface. A particle
with div r_a below the threshold (DualSPHysics's ShiftTFS: 1.5 in 2D, 2.75
in 3D) is not shifted, as in DualSPHysics.

The shift enters the position update as a velocity, delta r_a / dt =
-A h |v_a| grad C_a (`shifting_velocity`), like the XSPH correction;
velocity and density are not corrected for it.
"""
from __future__ import annotations

import math

from numba import njit, prange

from fsi.sph.kernels import kernel_and_gradient
from fsi.sph.neighbors import clipped_row_range, offset_in_cell, row_count, row_offsets
from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)

#: the divergence of position below which a particle counts as free surface
#: and is not shifted (DualSPHysics's ShiftTFS), by dimension
FREE_SURFACE_DIVERGENCE = {2: 1.5, 3: 2.75}


@njit(cache=True, parallel=True, fastmath=True)
def fill_shifting_velocity(particles, grid, constants, inverse_h, coefficient_h, surface_divergence,
                           shifting_velocity, position_divergence):
    """shifting_velocity (N, 3) [m/s]: -A h |v_a| grad C_a for fluid particles
    inside the fluid, 0 elsewhere; position_divergence (N,) [-]: div r_a for
    fluid particles (0 for boundary ones). coefficient_h = A h [m];
    inverse_h = 1 / h [1/m]; particles, grid and constants: fsi.sph.groups."""
    position, velocity, density, mass, kind = (particles.position, particles.velocity, particles.density,
                                               particles.mass, particles.kind)
    cell_start, order, cell_of, shape, reach = grid.cell_start, grid.order, grid.cell_of, grid.shape, grid.reach
    origin, cell_size = grid.origin, grid.cell_size
    support, alpha_d, kernel_id = constants.support, constants.alpha_d, constants.kernel_id
    support2 = support * support
    inverse_cell_size = 1.0 / cell_size
    radius_cells = support * inverse_cell_size
    for a in prange(position.shape[0]):
        for d in range(3):
            shifting_velocity[a, d] = 0.0
        position_divergence[a] = 0.0
        if kind[a] != FLUID:
            continue
        xa = position[a, 0]
        ya = position[a, 1]
        za = position[a, 2]
        offset_x, offset_y, offset_z = offset_in_cell(xa, ya, za, origin, inverse_cell_size, shape, cell_of[a])
        gradient_x = 0.0
        gradient_y = 0.0
        gradient_z = 0.0
        divergence = 0.0
        for row in range(row_count(shape, reach)):
            dy, dz = row_offsets(row, shape, reach)
            start, end = clipped_row_range(cell_start, shape, cell_of[a], offset_x, offset_y, offset_z,
                                           dy, dz, reach, radius_cells)
            for k in range(start, end):
                b = order[k]
                rx = xa - position[b, 0]
                ry = ya - position[b, 1]
                rz = za - position[b, 2]
                r2 = rx * rx + ry * ry + rz * rz
                if r2 >= support2 or r2 < 1e-24:
                    continue
                factor = kernel_and_gradient(math.sqrt(r2), inverse_h, alpha_d, kernel_id)[1]
                volume_factor = float(mass[b]) / float(density[b]) * factor
                gradient_x += volume_factor * rx
                gradient_y += volume_factor * ry
                gradient_z += volume_factor * rz
                divergence -= volume_factor * r2
        position_divergence[a] = divergence
        if divergence < surface_divergence:
            continue
        vx = float(velocity[a, 0])
        vy = float(velocity[a, 1])
        vz = float(velocity[a, 2])
        scale = -coefficient_h * math.sqrt(vx * vx + vy * vy + vz * vz)
        shifting_velocity[a, 0] = scale * gradient_x
        shifting_velocity[a, 1] = scale * gradient_y
        shifting_velocity[a, 2] = scale * gradient_z
