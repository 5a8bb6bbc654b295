"""Kernel-weighted sums over the particles around a point (seed Eq. 2):
the building block of the Shepard filter and of the measurement probes."""
from __future__ import annotations

import math

import numpy as np

from numba import njit

from fsi.sph.kernels import kernel_value
from fsi.sph.neighbors import cell_containing, row_count, row_offsets, row_range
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


#: sum_b V_b W at which a point counts as wet: half a kernel's worth of fluid,
#: the free-surface criterion of DualSPHysics's GaugeSwl (masslimit 0.5 of the
#: full-support sum). A lone droplet (V W(0) < 0.5) does not count.
WET_FRACTION = 0.5
#: a wave gauge's samples down its line, in dp (linearly interpolated between them)
GAUGE_STEP = 0.25


@njit(cache=True)
def surface_elevation(columns_xy, z_bottom, z_top, step, position, density, mass, kind,
                      cell_start, order, origin, cell_size, shape, reach, h, alpha_d, kernel_id, wet_fraction,
                      result):
    """For each vertical line, the highest z in [z_bottom, z_top] whose fluid
    volume fraction sum_b V_b W reaches wet_fraction, linearly interpolated
    between samples `step` apart; NaN where the whole line is dry."""
    for g in range(columns_xy.shape[0]):
        x = columns_xy[g, 0]
        y = columns_xy[g, 1]
        result[g] = np.nan
        above = 0.0
        z = z_top[g]
        while z >= z_bottom[g] - 1e-12:
            cell = cell_containing(x, y, z, origin, cell_size, shape)
            _, fraction, _ = kernel_sums(x, y, z, cell, position, density, mass, kind, density, True,
                                         cell_start, order, shape, reach, h, alpha_d, kernel_id)
            if fraction >= wet_fraction:
                if z < z_top[g]:
                    # between this wet sample and the dry one above it
                    result[g] = z + step * (fraction - wet_fraction) / max(fraction - above, 1e-12)
                else:
                    result[g] = z
                break
            above = fraction
            z -= step


def free_surface_elevation(state, cells, constants, columns_xy, z_bottom, z_top, step: float) -> "np.ndarray":
    """(G,) m, surface_elevation on the lines columns_xy ((G, 2) m) from
    z_top down to z_bottom ((G,) m each) for `state` on its grid `cells`,
    with the fluid rates' kernel `constants`; NaN where a line is dry."""
    elevation = np.empty(len(columns_xy))
    surface_elevation(columns_xy, z_bottom, z_top, step, state.position, state.density, state.mass, state.kind,
                      cells.cell_start, cells.order, cells.origin, cells.cell_size, cells.shape, cells.reach,
                      constants.h, constants.alpha_d, constants.kernel_id, WET_FRACTION, elevation)
    return elevation
