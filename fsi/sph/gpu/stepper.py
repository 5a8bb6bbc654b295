"""A case stepped on the GPU: the particles live in device memory, and each
step is the neighbour grid, the rates (fsi.sph.gpu.particle_rates), the
CFL time step, Verlet and, every M steps, the Shepard filter, all CUDA
kernels (fsi.sph.gpu.kernels); two numbers (the time step's limits) and
the grid's cell counts cross to the host per step. Simulation(case,
device="gpu") steps through this and copies the state back
(DeviceStepper.copy_to) when it is read.

What it runs: fluid and fixed walls with DBC, the Verlet scheme, the
Shepard filter, XSPH, the tensile correction, artificial and laminar
viscosity and density diffusion. Anything else is refused before a kernel
runs (unsupported_features)."""
from __future__ import annotations

import math

import numpy as np

from fsi.config import ConfigError, IntegratorName, SPHParameters, WallTreatment
from fsi.sph.gpu import require_cuda
from fsi.sph.groups import GridArrays, PairConstants, ParticleArrays, RateArrays
from fsi.sph.integrators import euler_step_due
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.terms import diffusion
from fsi.sph.timestep import time_step_from_limits


def unsupported_features(case) -> list[str]:
    """What `case` has that the GPU path does not run (empty: it runs)."""
    p = case.parameters
    found = []
    kinds = set(np.unique(case.state.kind).tolist())
    if int(ParticleKind.BODY_BOUNDARY) in kinds or case.bodies:
        found.append("free bodies")
    if int(ParticleKind.MOVING_BOUNDARY) in kinds or case.motions:
        found.append("moving boundaries")
    if case.open_boundaries:
        found.append("inlets and outlets")
    if case.periodic:
        found.append("periodic boundaries")
    if case.damping_zones:
        found.append("damping zones")
    if p.wall_treatment is not WallTreatment.DBC:
        found.append(f"wall treatment {p.wall_treatment.value} (DBC only)")
    if p.integrator is not IntegratorName.VERLET:
        found.append(f"integrator {p.integrator.value} (Verlet only)")
    if p.shifting_coefficient > 0.0:
        found.append("particle shifting")
    return found


def refuse_unsupported(case) -> None:
    """A ConfigError naming what `case` has that the GPU path does not run."""
    missing = unsupported_features(case)
    if missing:
        raise ConfigError(f"case {case.name!r} has what the GPU path does not run yet: {', '.join(missing)}; "
                          "run it with --device cpu")


class DeviceStepper:
    """The device arrays of one case and the kernels that step them.

    state arrays (device): position (N, 3) float64 m, velocity (N, 3)
    float32 m/s, density (N,) float32 kg/m^3, mass (N,) float32 kg, kind
    (N,) int8, and the Verlet history velocity_previous, density_previous;
    rates (device): acceleration (N, 3) float32 m/s^2, density_rate (N,)
    float32 kg/m^3/s, xsph_velocity (N, 3) float32 m/s, signal_speed (N,)
    float32 m/s; grid (device): cell_of (N,) int32, order (N,) int32,
    cell_start (cells + 1,) int32 over cells of one support (27 around a
    particle) spanning the case's domain, particles outside it counted in
    its edge cells."""

    def __init__(self, case):
        refuse_unsupported(case)
        self.cuda = require_cuda()
        from fsi.sph.gpu import kernels
        self.kernels = kernels
        self.parameters: SPHParameters = case.parameters
        self.constants = PairConstants.from_parameters(self.parameters)
        self.upload(case.state)
        self._set_up_grid(case.domain)
        self._laminar_nu = self.constants.laminar_nu if self.constants.laminar_nu > 0.0 else None
        self._diffusion_id = self.constants.diffusion_id if self.constants.diffusion_id != diffusion.NONE else None
        self.steps_taken = 0

    def upload(self, state: ParticleState) -> None:
        """The device's state and rates made anew from `state` (at the start,
        and after the host's guards removed rows)."""
        cuda = self.cuda
        self.count = n = state.count
        self.position = cuda.to_device(np.ascontiguousarray(state.position))
        self.velocity = cuda.to_device(np.ascontiguousarray(state.velocity))
        self.density = cuda.to_device(np.ascontiguousarray(state.density))
        self.mass = cuda.to_device(np.ascontiguousarray(state.mass))
        self.kind = cuda.to_device(np.ascontiguousarray(state.kind))
        self.group = cuda.to_device(np.ascontiguousarray(state.group))
        self.velocity_previous = cuda.to_device(np.ascontiguousarray(state.velocity_previous))
        self.density_previous = cuda.to_device(np.ascontiguousarray(state.density_previous))
        self.acceleration = cuda.device_array((n, 3), dtype=np.float32)
        self.density_rate = cuda.device_array(n, dtype=np.float32)
        self.xsph_velocity = cuda.device_array((n, 3), dtype=np.float32)
        self.signal_speed = cuda.device_array(n, dtype=np.float32)
        self.no_shift = cuda.device_array((0, 3), dtype=np.float32)
        self.no_constraint = cuda.device_array((0, 7), dtype=np.float32)     # mDBC's no-penetration (refused here)
        self.filtered = cuda.device_array(n, dtype=np.float32)
        self.cell_of = cuda.device_array(n, dtype=np.int32)
        self.order = cuda.device_array(n, dtype=np.int32)

    def _set_up_grid(self, domain) -> None:
        """Cells of one support over the domain and a margin of one cell."""
        cuda = self.cuda
        support = self.constants.support
        lower = np.array(domain.lower_m, dtype=float) - support
        upper = np.array(domain.upper_m, dtype=float) + support
        if self.parameters.dim == 2:
            lower[1] = upper[1] = 0.0
        self.cell_size = support
        self.shape = (np.floor((upper - lower) / support).astype(np.int64) + 1)
        cells = int(np.prod(self.shape))
        self.device_lower = cuda.to_device(lower)
        self.device_shape = cuda.to_device(self.shape)
        self.cell_count = cuda.device_array(cells, dtype=np.int32)
        self.cell_start = cuda.device_array(cells + 1, dtype=np.int32)
        self.cursor = cuda.device_array(cells, dtype=np.int32)
        self.unused_wet = cuda.device_array(cells, dtype=np.bool_)
        self.limits = cuda.device_array(2, dtype=np.float64)
        self.nonfinite = cuda.device_array(1, dtype=np.int32)

    # -- the groups the kernels take ---------------------------------------
    def particles(self) -> ParticleArrays:
        return ParticleArrays(self.position, self.velocity, self.density, self.mass, self.kind, self.group)

    def grid(self) -> GridArrays:
        return GridArrays(self.cell_start, self.order, self.cell_of, self.device_shape, 1, self.device_lower,
                          float(self.cell_size), self.unused_wet)

    def rate_arrays(self) -> RateArrays:
        return RateArrays(self.acceleration, self.density_rate, self.xsph_velocity, self.signal_speed,
                          self.no_shift)

    # -- the step ------------------------------------------------------------
    def build_grid(self) -> None:
        """Cells of the current positions; their starts are a prefix sum of the
        counts taken on the host (one int per cell each way)."""
        k, n = self.kernels, self.count
        k.zero_counts[k.blocks(len(self.cell_count)), k.THREADS_PER_BLOCK](self.cell_count)
        k.assign_cells[k.blocks(n), k.THREADS_PER_BLOCK](self.position, self.device_lower, 1.0 / self.cell_size,
                                                          self.device_shape, self.cell_of, self.cell_count)
        counts = self.cell_count.copy_to_host()
        start = np.zeros(len(counts) + 1, dtype=np.int32)
        np.cumsum(counts, out=start[1:])
        self.cell_start.copy_to_device(start)
        self.cursor.copy_to_device(start[:-1])
        k.scatter_by_cell[k.blocks(n), k.THREADS_PER_BLOCK](self.cell_of, self.cursor, self.order)

    def evaluate(self) -> None:
        """The rates of the current state (grid built first)."""
        self.build_grid()
        k = self.kernels
        k.particle_rates[k.blocks(self.count), k.THREADS_PER_BLOCK](
            self.particles(), self.grid(), self.constants, self._laminar_nu, self._diffusion_id,
            self.rate_arrays())

    def time_step(self) -> float:
        p = self.parameters
        if p.fixed_time_step_s is not None:
            return p.fixed_time_step_s
        k = self.kernels
        self.limits.copy_to_device(np.zeros(2))
        self.nonfinite.copy_to_device(np.zeros(1, dtype=np.int32))
        k.time_step_limits[k.blocks(self.count), k.THREADS_PER_BLOCK](self.kind, self.acceleration,
                                                                      self.signal_speed, self.limits, self.nonfinite)
        if int(self.nonfinite.copy_to_host()[0]):
            return math.nan
        force2, signal = self.limits.copy_to_host()
        return time_step_from_limits(p, float(force2), float(signal))

    def step(self) -> float:
        """One Verlet step; returns dt [s] (NaN where a rate was not finite:
        the caller's guard names it)."""
        p = self.parameters
        k = self.kernels
        self.evaluate()
        dt = self.time_step()
        if not math.isfinite(dt) or dt <= 0.0:
            return dt
        euler = euler_step_due(self.steps_taken, p.verlet_euler_every_steps)
        k.verlet[k.blocks(self.count), k.THREADS_PER_BLOCK](
            self.kind, self.position, self.velocity, self.density, self.velocity_previous, self.density_previous,
            self.acceleration, self.density_rate, self.xsph_velocity, self.no_shift, self.no_constraint, dt, euler,
            p.reference_density_kg_m3)
        self.steps_taken += 1
        if p.shepard_every_steps and self.steps_taken % p.shepard_every_steps == 0:
            self.filter_density()
        return dt

    def filter_density(self) -> None:
        self.build_grid()
        k, c = self.kernels, self.constants
        k.shepard[k.blocks(self.count), k.THREADS_PER_BLOCK](
            self.position, self.density, self.mass, self.kind, self.cell_start, self.order, self.cell_of,
            self.device_shape, 1, c.h, c.alpha_d, c.kernel_id, self.filtered)
        k.take_shepard[k.blocks(self.count), k.THREADS_PER_BLOCK](self.density, self.density_previous, self.filtered)

    # -- back to the host ----------------------------------------------------
    def copy_to(self, state: ParticleState) -> None:
        """The device's state into `state`'s arrays (rows as on the host: the
        device never reorders them)."""
        self.position.copy_to_host(state.position)
        self.velocity.copy_to_host(state.velocity)
        self.density.copy_to_host(state.density)
        self.velocity_previous.copy_to_host(state.velocity_previous)
        self.density_previous.copy_to_host(state.density_previous)

    def rates_to(self, rates) -> None:
        """The device's last rates into a fsi.sph.rates.Rates of the same rows."""
        self.acceleration.copy_to_host(rates.acceleration)
        self.density_rate.copy_to_host(rates.density_rate)
        self.xsph_velocity.copy_to_host(rates.xsph_velocity)
        self.signal_speed.copy_to_host(rates.signal_speed)
