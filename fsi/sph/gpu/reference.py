"""The GPU path's per-particle rates (fsi.sph.gpu.particle_rates) run by
the CPU, one particle after another: the same function the CUDA
kernel calls, so that the device's physics is checked against the CPU's
fused pair loop without a GPU or the simulator's slowness."""
from __future__ import annotations

from numba import njit

from fsi.sph.gpu.particle_rates import store_particle_rates


@njit(cache=True)
def all_particle_rates(particles, grid, constants, laminar_nu, diffusion_id, rates):
    for a in range(particles.kind.shape[0]):
        store_particle_rates(a, particles, grid, constants, laminar_nu, diffusion_id, rates)
