"""Shepard density filter, seed Eqs. 10-11 (zeroth-order kernel correction):

    rho_a_new = sum_b m_b W_ab / sum_b (m_b / rho_b) W_ab,

the sums over fluid and boundary neighbours and the particle itself. Applied
to fluid particles only, every M ~ 30 steps, to damp the pressure noise of
weakly compressible SPH."""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from fsi.sph.interpolation import kernel_sums
from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)


@njit(cache=True, fastmath=True)
def filtered_density(a, position, density, mass, kind, cell_start, order, cell_of, shape, reach, h, alpha_d,
                     kernel_id):
    """Particle a's filtered density (Eq. 10-11) if fluid, else its own; the
    CPU loop below and the GPU path (fsi.sph.gpu) both call it."""
    if kind[a] != FLUID:
        return density[a]
    # the particle itself is in the sums, with W(0)
    mass_sum, volume_sum, _ = kernel_sums(position[a, 0], position[a, 1], position[a, 2], cell_of[a],
                                          position, density, mass, kind, density, False,
                                          cell_start, order, shape, reach, h, alpha_d, kernel_id)
    return mass_sum / volume_sum


@njit(cache=True, inline="always")
def take_filtered(a, density, density_previous, filtered):
    """density <- filtered, and the Verlet history rho^{n-1} scaled by the
    same factor, so that the two interleaved leapfrog sequences stay together
    (in place: no copy of the old densities)."""
    density_previous[a] *= float(filtered[a]) / density[a]
    density[a] = filtered[a]


@njit(cache=True, parallel=True, fastmath=True)
def shepard_filter(position, density, mass, kind, cell_start, order, cell_of, shape, reach,
                   h, alpha_d, kernel_id, filtered):
    """Write the filtered density of fluid particles (others copied) to `filtered`."""
    for a in prange(position.shape[0]):
        filtered[a] = filtered_density(a, position, density, mass, kind, cell_start, order, cell_of, shape, reach,
                                       h, alpha_d, kernel_id)


@njit(cache=True, parallel=True)
def _take_filtered(density, density_previous, filtered):
    for a in prange(density.shape[0]):
        take_filtered(a, density, density_previous, filtered)


def apply_shepard(state, cells, constants, work: np.ndarray | None = None) -> np.ndarray:
    """Filter the fluid densities (and scale the Verlet history) in place.
    `work`: the array returned by the last call, which the filtered densities
    go through, so that a step allocates nothing; it is replaced only when
    too short. Returns it for the next call."""
    if work is None or len(work) < state.count:
        work = np.empty(state.count, dtype=state.density.dtype)
    filtered = work[:state.count]
    shepard_filter(state.position, state.density, state.mass, state.kind,
                   cells.cell_start, cells.order, cells.cell_of, cells.shape, cells.reach,
                   constants.h, constants.alpha_d, constants.kernel_id, filtered)
    _take_filtered(state.density, state.density_previous, filtered)
    return work
