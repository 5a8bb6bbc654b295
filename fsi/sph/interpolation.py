"""Kernel-weighted sums over the particles around a point (seed Eq. 2):
the building block of the Shepard filter and of the measurement probes."""
from __future__ import annotations

import math

from numba import njit

from fsi.sph.kernels import kernel_value
from fsi.sph.neighbors import row_count, row_offsets, row_range
from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)


@njit(cache=True, inline="always")
def kernel_sums(x, y, z, cell, position, density, mass, kind, values, fluid_only,
                cell_start, order, shape, reach, h, alpha_d, kernel_id):
    """(sum_b m_b W, sum_b V_b W, sum_b values_b V_b W) over the particles b
    within 2h of (x, y, z) in `cell` and its neighbours, V_b = m_b / rho_b;
    over fluid particles only where fluid_only. A particle sitting on the
    point counts with W(0)."""
    support2 = 4.0 * h * h
    mass_sum = 0.0
    volume_sum = 0.0
    value_sum = 0.0
    for row in range(row_count(shape, reach)):
        dy, dz = row_offsets(row, shape, reach)
        start, end = row_range(cell_start, shape, cell, dy, dz, reach)
        for k in range(start, end):
            b = order[k]
            if fluid_only and kind[b] != FLUID:
                continue
            rx = x - position[b, 0]
            ry = y - position[b, 1]
            rz = z - position[b, 2]
            r2 = rx * rx + ry * ry + rz * rz
            if r2 >= support2:
                continue
            w = kernel_value(math.sqrt(r2) / h, alpha_d, kernel_id)
            m_b = float(mass[b])               # single-precision state, double sums
            volume_w = m_b / density[b] * w
            mass_sum += m_b * w
            volume_sum += volume_w
            value_sum += values[b] * volume_w
    return mass_sum, volume_sum, value_sum
