"""The GPU path's CUDA kernels (numba-cuda), one thread per particle or
cell. Each calls the physics the CPU path calls (the neighbour-loop helpers
of fsi.sph.neighbors, fsi.sph.gpu.particle_rates, Verlet's
fsi.sph.integrators.verlet_particle, the Shepard filter's
fsi.sph.terms.shepard.filtered_density): numba-cuda compiles a Numba
function called from a kernel for the device. Importing this module needs
numba-cuda (fsi.sph.gpu.require_cuda says so first).

In Numba's CUDA simulator (NUMBA_ENABLE_CUDASIM=1) a kernel is Python run
once per thread, and its arrays are the simulator's wrappers, which a
compiled Numba function cannot take: there, `device_function` hands the
called function the NumPy arrays inside them (and it runs compiled for
the CPU), so that each thread's arithmetic is the CPU's and the kernels'
own code (indices, atomics, launches) is what the simulator tests."""
from __future__ import annotations

import math

from numba import config, cuda

from fsi.sph.gpu import particle_rates as rates_module
from fsi.sph.integrators import verlet_particle as _verlet_particle
from fsi.sph.particles import ParticleKind
from fsi.sph.terms.shepard import filtered_density as _filtered_density, take_filtered as _take_filtered

FLUID = int(ParticleKind.FLUID)

#: threads per block of every launch
THREADS_PER_BLOCK = 128


def _host_array(value):
    """The NumPy array inside a simulator array (or a NamedTuple of them); anything else as it is."""
    inner = getattr(value, "_item", value)               # an array argument of the kernel itself
    if hasattr(inner, "_ary"):
        return inner._ary
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        return type(value)(*(_host_array(field) for field in value))
    return value


def device_function(function):
    """`function` as a kernel calls it: itself on a GPU (numba-cuda compiles
    it for the device), and in the simulator a call that unwraps its arrays."""
    if not config.ENABLE_CUDASIM:
        return function

    def call(*arguments):
        return function(*(_host_array(argument) for argument in arguments))
    return call


store_particle_rates = device_function(rates_module.store_particle_rates)
verlet_particle = device_function(_verlet_particle)
filtered_density = device_function(_filtered_density)
take_filtered = device_function(_take_filtered)


def blocks(count: int) -> int:
    return max(1, (count + THREADS_PER_BLOCK - 1) // THREADS_PER_BLOCK)


@cuda.jit
def assign_cells(position, lower, inverse_cell_size, shape, cell_of, cell_count):
    """cell_of[i]: particle i's linear cell (clamped to the grid), and the
    particles per cell counted into cell_count (zeroed before)."""
    i = cuda.grid(1)
    if i < position.shape[0]:
        ix = min(max(int(math.floor((position[i, 0] - lower[0]) * inverse_cell_size)), 0), shape[0] - 1)
        iy = min(max(int(math.floor((position[i, 1] - lower[1]) * inverse_cell_size)), 0), shape[1] - 1)
        iz = min(max(int(math.floor((position[i, 2] - lower[2]) * inverse_cell_size)), 0), shape[2] - 1)
        cell = ix + shape[0] * (iy + shape[1] * iz)
        cell_of[i] = cell
        cuda.atomic.add(cell_count, cell, 1)


@cuda.jit
def scatter_by_cell(cell_of, cursor, order):
    """order: the particles grouped by cell; cursor starts at each cell's
    first slot (cell_start) and ends at the next cell's."""
    i = cuda.grid(1)
    if i < cell_of.shape[0]:
        slot = cuda.atomic.add(cursor, cell_of[i], 1)
        order[slot] = i


@cuda.jit
def zero_counts(counts):
    c = cuda.grid(1)
    if c < counts.shape[0]:
        counts[c] = 0


@cuda.jit
def particle_rates(particles, grid, constants, laminar_nu, diffusion_id, rates):
    a = cuda.grid(1)
    if a < particles.kind.shape[0]:
        store_particle_rates(a, particles, grid, constants, laminar_nu, diffusion_id, rates)


@cuda.jit
def time_step_limits(kind, acceleration, signal_speed, limits, nonfinite):
    """limits[0] <- max |f_a|^2 over fluid, limits[1] <- max signal speed
    (both zeroed before); nonfinite[0] counts particles with a non-finite rate."""
    i = cuda.grid(1)
    if i < kind.shape[0]:
        speed = signal_speed[i]
        f2 = 0.0
        if kind[i] == FLUID:
            f2 = acceleration[i, 0] ** 2 + acceleration[i, 1] ** 2 + acceleration[i, 2] ** 2
        if not (math.isfinite(speed) and math.isfinite(f2)):
            cuda.atomic.add(nonfinite, 0, 1)
            return
        cuda.atomic.max(limits, 0, f2)
        cuda.atomic.max(limits, 1, speed)


@cuda.jit
def verlet(kind, position, velocity, density, velocity_previous, density_previous, acceleration, density_rate,
           xsph, shift, constraint, dt, euler, rho0):
    i = cuda.grid(1)
    if i < position.shape[0]:
        verlet_particle(i, kind, position, velocity, density, velocity_previous, density_previous,
                        acceleration, density_rate, xsph, shift, constraint, dt, euler, rho0)


@cuda.jit
def shepard(position, density, mass, kind, cell_start, order, cell_of, shape, reach, h, alpha_d, kernel_id,
            filtered):
    a = cuda.grid(1)
    if a < position.shape[0]:
        filtered[a] = filtered_density(a, position, density, mass, kind, cell_start, order, cell_of, shape, reach,
                                       h, alpha_d, kernel_id)


@cuda.jit
def take_shepard(density, density_previous, filtered):
    a = cuda.grid(1)
    if a < density.shape[0]:
        take_filtered(a, density, density_previous, filtered)
