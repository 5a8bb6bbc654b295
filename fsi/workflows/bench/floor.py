"""The floor the solver is measured against: a plain cell-list pair loop
that computes only what no SPH step can skip, the kernel gradient, the
pressure term of the momentum equation (seed Eq. 5, no viscosity) and the
continuity sum (seed Eq. 7), for every particle over every neighbour.

Its time per pass on the same particles, taken in the same run, says how
much all the rest of the solver's work (viscosity, XSPH, the tensile
correction, boundary logic, neighbour grid, integration, guards) costs."""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fsi.sph.kernels import gradient_factor
from fsi.sph.neighbors import count_interacting_pairs, row_count, row_offsets, row_range
from fsi.sph.particles import ParticleKind
from fsi.sph.terms.eos import pressure as eos_pressure


@njit(cache=True, parallel=True, fastmath=True)
def floor_pass(position, velocity, density, pressure, mass, cell_start, order, cell_of, shape, reach,
               h, alpha_d, kernel_id, acceleration, density_rate):
    support2 = 4.0 * h * h
    for a in prange(position.shape[0]):
        ax = 0.0
        ay = 0.0
        az = 0.0
        drho = 0.0
        rho_a = float(density[a])               # double arithmetic, as the solver's pair loop
        pa = pressure[a] / (rho_a * rho_a)
        for row in range(row_count(shape, reach)):
            dy, dz = row_offsets(row, shape, reach)
            start, end = row_range(cell_start, shape, cell_of[a], dy, dz, reach)
            for k in range(start, end):
                b = order[k]
                rx = position[a, 0] - position[b, 0]
                ry = position[a, 1] - position[b, 1]
                rz = position[a, 2] - position[b, 2]
                r2 = rx * rx + ry * ry + rz * rz
                if r2 >= support2 or r2 < 1e-24:
                    continue
                factor = gradient_factor(math.sqrt(r2), h, alpha_d, kernel_id)
                rho_b = float(density[b])
                m_b = float(mass[b])
                coefficient = m_b * (pa + pressure[b] / (rho_b * rho_b)) * factor
                ax -= coefficient * rx
                ay -= coefficient * ry
                az -= coefficient * rz
                drho += m_b * factor * ((float(velocity[a, 0]) - velocity[b, 0]) * rx
                                        + (float(velocity[a, 1]) - velocity[b, 1]) * ry
                                        + (float(velocity[a, 2]) - velocity[b, 2]) * rz)
        acceleration[a, 0] = ax
        acceleration[a, 1] = ay
        acceleration[a, 2] = az
        density_rate[a] = drho


def fluid_pairs(simulation) -> int:
    """The pairs within the support with a fluid particle in them, each once:
    the work of the solver's pair loop. Per particle it depends on the
    geometry (dry wall, free surface), not on the solver."""
    state = simulation.state
    return count_interacting_pairs(state.position, state.kind == ParticleKind.FLUID,
                                   simulation.parameters.support_radius_m)


def time_floor(simulation, passes: int) -> float:
    """Seconds per floor pass over the simulation's present particles (the
    first pass compiles and is not timed)."""
    import time

    state, c = simulation.state, simulation.fluid_rates.constants
    cells = simulation.neighbour_grid(state)          # the solver's own grid for these particles
    pressure = eos_pressure(state.density, c.rho0, c.tait_b, c.gamma)
    acceleration = np.zeros((state.count, 3))
    density_rate = np.zeros(state.count)
    arguments = (state.position, state.velocity, state.density, pressure, state.mass, cells.cell_start,
                 cells.order, cells.cell_of, cells.shape, cells.reach, c.h, c.alpha_d, c.kernel_id, acceleration, density_rate)
    floor_pass(*arguments)
    start = time.perf_counter()
    for _ in range(passes):
        floor_pass(*arguments)
    return (time.perf_counter() - start) / passes
