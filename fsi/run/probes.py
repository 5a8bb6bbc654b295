"""Measurements taken from the particles during a run."""
from __future__ import annotations

import numpy as np
from numba import njit

from fsi.sph.interpolation import kernel_sums
from fsi.sph.neighbors import CellList, cell_containing
from fsi.sph.terms.eos import pressure as eos_pressure

#: sum_b V_b W_b below which an interpolation is not Shepard-corrected
KERNEL_CORRECTION_LIMIT = 0.5


@njit(cache=True)
def _interpolate_pressure(points, position, density, mass, kind, pressure,
                          cell_start, order, origin, cell_size, shape, reach, h, alpha_d, kernel_id,
                          kernel_correction_limit, result):
    for p in range(points.shape[0]):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        cell = cell_containing(x, y, z, origin, cell_size, shape)
        _, weights, weighted = kernel_sums(x, y, z, cell, position, density, mass, kind, pressure, True,
                                           cell_start, order, shape, reach, h, alpha_d, kernel_id)
        # Shepard-correct only a well-filled support, else the plain sum
        result[p] = weighted / weights if weights >= kernel_correction_limit else weighted


def pressure_at(points: np.ndarray, simulation, cells: CellList | None = None) -> np.ndarray:
    """Pressure [Pa] at each of the (P, 3) points: an SPH interpolation over
    fluid particles, sum_b p_b V_b W, divided by sum_b V_b W (Shepard) where
    that sum reaches KERNEL_CORRECTION_LIMIT. This is how DualSPHysics's
    MeasureTool reads pressure points in its dam-break example (-kclimit:0.5
    -kcusedummy:0): a point that only a few particles reach, such as a wall
    gauge touched by the thin tip of a surge, is not normalised up to the
    pressure of those few particles. 0 where no fluid is within 2h. `cells`:
    a grid of the present positions with cell size 2h, if the caller has one."""
    points = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
    state = simulation.state
    p = simulation.parameters
    c = simulation.fluid_rates.constants
    # its own grid: the step's grid is stale once particles have moved or left
    if cells is None:
        cells = CellList.build(state.position, p.support_radius_m)
    pressure = eos_pressure(state.density, p.reference_density_kg_m3, p.tait_b_pa, p.eos_gamma)
    result = np.zeros(len(points))
    _interpolate_pressure(points, state.position, state.density, state.mass, state.kind, pressure,
                          cells.cell_start, cells.order, cells.origin, cells.cell_size, cells.shape, cells.reach,
                          c.h, c.alpha_d, c.kernel_id, KERNEL_CORRECTION_LIMIT, result)
    return result
