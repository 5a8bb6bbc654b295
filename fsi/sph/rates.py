"""One fused pass over all neighbour pairs: every pair term of `fsi.sph.terms`
evaluated together, each pair once per step: the kernel gradient and the
pressure and viscosity coefficients are the same from either side, so one
evaluation gives both particles their share (only the density diffusion's
hydrostatic part is evaluated for each side).

For a fluid particle a the sums run over all neighbours (fluid and boundary).
For a boundary particle (DBC, Crespo et al. 2007) they run over fluid
neighbours only: its density follows the continuity equation and its
"acceleration" is the force per unit mass the fluid exerts on it (seed Eq. 12),
which the coupling sums into body wrenches. Boundary-boundary pairs do not
interact, except that a body particle also feels the boundary particles of
walls and of other bodies through the same DBC terms (continuity, pressure,
viscosity), as floating particles do in DualSPHysics: that keeps a body from
passing through a wall or another body, and lets it rest on the floor. This
part is a pass of its own over the awake body particles (`contact_rates`),
kept apart in `contact_acceleration` (the wall feels no reaction; it does not
move): out of the pair loop, whose every pair would otherwise test for it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numba
from numba import njit, prange

from fsi.config import DensityDiffusion, SPHParameters
from fsi.sph.kernels import KERNEL_IDS, CUBIC_SPLINE, kernel_and_gradient, kernel_value, normalisation
from fsi.sph.neighbors import CellList, clipped_row_range, offset_in_cell
from fsi.sph.pair_list import PairList
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.sph.terms import diffusion
from fsi.sph.terms.continuity import continuity_contribution
from fsi.sph.terms.eos import sound_speed, tait_pressure
from fsi.sph.terms.laminar import laminar_factor
from fsi.sph.terms.momentum import pressure_coefficient
from fsi.sph.terms.shifting import FREE_SURFACE_DIVERGENCE, fill_shifting_velocity
from fsi.sph.terms.tensile import artificial_pressure, tensile_term
from fsi.sph.terms.viscosity import monaghan_pi, mu
from fsi.sph.terms.xsph import xsph_weight

FLUID = int(ParticleKind.FLUID)
BODY = int(ParticleKind.BODY_BOUNDARY)
FIXED = int(ParticleKind.FIXED_BOUNDARY)

#: the skin of the pair list (fsi.sph.pair_list) as a fraction of the support. The list is
#: found anew once a particle has moved half of it (0.14 dp at h = 1.41 dp): every 22
#: steps in the bench's 2D dam break at 6e3 particles, every 55 at 2e4. At 0.05 and 0.1
#: the 2D step cost the same to within the noise. The list holds 1.4 times the pairs within
#: the support at the start (lattice shells lie at 2.83 and 3 dp, just beyond 2h = 2.82 dp)
PAIR_LIST_SKIN = 0.1

DIFFUSION_IDS = {
    DensityDiffusion.NONE: diffusion.NONE,
    DensityDiffusion.MOLTENI_COLAGROSSI: diffusion.MOLTENI_COLAGROSSI,
    DensityDiffusion.FOURTAKAS: diffusion.FOURTAKAS,
}


@dataclass(frozen=True)
class PairConstants:
    """Scalars the pair loop needs, derived once from SPHParameters."""

    h: float
    support: float
    alpha_d: float
    kernel_id: int
    eta2: float
    alpha_visc: float
    alpha_visc_wall: float
    alpha_visc_contact: float
    laminar_nu: float
    xsph_eps: float
    tensile_inverse_w_dp: float     # 1 / W(dp), 0 when the correction is off
    diffusion_id: int
    delta_h_c0: float
    rho0: float
    tait_b: float
    gamma: float
    c0: float
    gravity: tuple

    @classmethod
    def from_parameters(cls, p: SPHParameters) -> "PairConstants":
        h = p.smoothing_length_m
        alpha = normalisation(p.kernel, p.dim, h)
        kid = KERNEL_IDS[p.kernel]
        tensile = p.tensile_correction and kid == CUBIC_SPLINE
        w_dp = kernel_value(p.particle_spacing_m / h, alpha, kid)
        return cls(h=h, support=2.0 * h, alpha_d=alpha, kernel_id=kid, eta2=0.01 * h * h,
                   alpha_visc=p.artificial_viscosity_alpha,
                   alpha_visc_wall=p.artificial_viscosity_alpha * p.wall_viscosity_factor,
                   alpha_visc_contact=p.contact_viscosity_alpha, laminar_nu=p.laminar_viscosity_m2_s,
                   xsph_eps=p.xsph_epsilon,
                   tensile_inverse_w_dp=1.0 / w_dp if tensile else 0.0,
                   diffusion_id=DIFFUSION_IDS[p.density_diffusion],
                   delta_h_c0=p.density_diffusion_delta * h * p.sound_speed_m_s,
                   rho0=p.reference_density_kg_m3, tait_b=p.tait_b_pa, gamma=p.eos_gamma,
                   c0=p.sound_speed_m_s, gravity=tuple(p.gravity_m_s2))


@dataclass
class Rates:
    """Time derivatives at one instant, one row per particle.

    acceleration        (N, 3) float32 m/s^2; gravity included for fluid; for
                        boundary particles the fluid force per unit mass on
                        them (Eq. 12)
    density_rate        (N,)   float32 kg/m^3/s (continuity + diffusion)
    xsph_velocity       (N, 3) float32 m/s, the XSPH correction eps sum(...) of Eq. 9
    signal_speed        (N,)   float32 m/s, c_a + max_b |mu_ab| for the Courant and
                        viscous time-step condition (0 for a dry wall particle,
                        which interacts with nothing); one array, not the sound
                        speed and max |mu| apart
    contact_acceleration (N, 3) float32 m/s^2, body particles: the force per unit mass
                        from walls and other bodies (DBC contact); zero elsewhere;
                        (0, 3) in a case without bodies, which never reads it
    shifting_velocity   (N, 3) float32 m/s, fluid particles' shift per unit time,
                        -A h |v| grad C (fsi.sph.terms.shifting), added to the
                        position update like xsph_velocity; (0, 3) when
                        shifting is off
    position_divergence (N,) float32, div r of each fluid particle (about dim
                        inside the fluid, less at the free surface), which
                        decides who is shifted; (0,) when shifting is off

    The pair loop sums in double and stores in single precision, as
    DualSPHysics does: a rate only scales a step's increment. A particle's
    pairs with the particles after it in the cell order are summed in double;
    those with earlier ones are added into its single-precision row as they
    come, one rounding each. Pair forces then cancel to single-precision
    round-off (tests/test_conservation.py); body wrenches are summed in
    double from the stored values.
    """

    acceleration: np.ndarray
    density_rate: np.ndarray
    xsph_velocity: np.ndarray
    signal_speed: np.ndarray
    contact_acceleration: np.ndarray
    shifting_velocity: np.ndarray
    position_divergence: np.ndarray

    @classmethod
    def empty(cls, n: int, bodies: bool = True, shifting: bool = False) -> "Rates":
        """bodies False: no contact accelerations kept (12 B per particle);
        shifting False: no shifting velocities or divergences (16 B)."""
        single = np.float32
        return cls(np.zeros((n, 3), single), np.zeros(n, single), np.zeros((n, 3), single), np.zeros(n, single),
                   np.zeros((n if bodies else 0, 3), single),
                   np.zeros((n if shifting else 0, 3), single), np.zeros(n if shifting else 0, single))


class FluidRates:
    """Evaluates Rates for a state; owns its work arrays between steps."""

    def __init__(self, parameters: SPHParameters, work_chunks: int | None = None, pair_list: bool | None = None):
        """work_chunks: runs of the cell order the pair loop is split into,
        one per Numba thread when None. pair_list: whether the pair loop
        takes its pairs from a pair list (fsi.sph.pair_list) rather than
        scanning the cells of the grid it is given; by default in 2D only
        (in 3D the list would need more memory than the particles)."""
        self.parameters = parameters
        self.work_chunks = work_chunks
        self.constants = PairConstants.from_parameters(parameters)
        self._rates: Rates | None = None
        self._tasks: np.ndarray | None = None      # the pair loop's work, rows of _passes
        support = self.constants.support
        self.pair_list = PairList(support, PAIR_LIST_SKIN * support) if (
            parameters.dim == 2 if pair_list is None else pair_list) else None
        self._list_passes: list[np.ndarray] = []   # the tasks over the pair list's grid, found with it
        self._all_awake = np.ones(1, dtype=np.bool_)
        self._awake_rows: tuple | None = None      # the rows_mark and the awake set _awake_indices were found for
        self._awake_bytes = b""
        self._awake_indices = np.zeros(0, dtype=np.int64)
        self._gravity = np.asarray(self.constants.gravity, dtype=np.float64)
        # None where a term is off: Numba compiles the pair loop without it (each 5-10 % of the loop)
        self._laminar_nu = self.constants.laminar_nu if self.constants.laminar_nu > 0.0 else None
        self._diffusion_id = self.constants.diffusion_id if self.constants.diffusion_id != diffusion.NONE else None
        self._y_axis = 1 if parameters.dim == 3 else None
        self.shifting = parameters.shifting_coefficient > 0.0
        self._shifting_coefficient_h = parameters.shifting_coefficient * parameters.smoothing_length_m
        surface = parameters.shifting_free_surface_divergence
        self._surface_divergence = FREE_SURFACE_DIVERGENCE[parameters.dim] if surface is None else surface

    def __call__(self, state: ParticleState, cells: CellList, body_awake: np.ndarray | None = None) -> Rates:
        """body_awake: (B,) bool per free body; an asleep body's particles are summed as dry wall."""
        n = state.count
        if self._rates is None or len(self._rates.density_rate) != n:
            self._rates = Rates.empty(n, bodies=bool(np.any(state.kind == BODY)), shifting=self.shifting)
        r = self._rates
        c = self.constants
        awake = self._all_awake if body_awake is None or len(body_awake) == 0 else body_awake
        zero_rates(r.acceleration, r.density_rate, r.xsph_velocity, r.signal_speed, r.contact_acceleration)
        pairs = self.pair_list
        if pairs is not None:
            if pairs.update(state, cells):
                self._list_passes = self._pair_list_passes(cells, state.kind)
            order, passes, partners, partner_counts = pairs.order, self._list_passes, pairs.partners, pairs.counts
        else:
            order, passes, partners, partner_counts = cells.order, self._passes(cells, state.kind), None, None
        for tasks in passes:
            pair_rates(
                state.position, state.velocity, state.density, state.mass, state.kind,
                cells.cell_start, order, cells.cell_of, cells.shape, cells.reach, cells.origin, cells.cell_size,
                cells.wet, tasks, partners, partner_counts, c.h, c.support, c.alpha_d, c.kernel_id, c.eta2,
                c.alpha_visc, c.alpha_visc_wall, self._laminar_nu, c.tensile_inverse_w_dp, self._diffusion_id,
                c.delta_h_c0, c.rho0, c.tait_b, c.gamma, c.c0, self._gravity, self._y_axis, r.acceleration,
                r.density_rate, r.xsph_velocity, r.signal_speed)
        if len(r.contact_acceleration):
            contact_rates(
                self._awake_body_particles(state, awake), state.position, state.velocity, state.density,
                state.mass, state.kind, state.group, cells.cell_start, cells.order, cells.cell_of,
                cells.shape, cells.reach, cells.origin, cells.cell_size, c.h, c.support, c.alpha_d, c.kernel_id,
                c.eta2, c.alpha_visc_contact, c.tensile_inverse_w_dp, c.rho0, c.tait_b, c.gamma, c.c0, r.density_rate,
                r.signal_speed, r.contact_acceleration)
        finish_rates(state.kind, state.group, awake, state.density, cells.cell_of, cells.wet, c.rho0, c.c0, c.gamma,
                     self._gravity, c.xsph_eps, r.acceleration, r.xsph_velocity, r.signal_speed)
        if self.shifting:
            fill_shifting_velocity(
                state.position, state.velocity, state.density, state.mass, state.kind,
                cells.cell_start, cells.order, cells.cell_of, cells.shape, cells.reach, cells.origin, cells.cell_size,
                1.0 / c.h, c.support, c.alpha_d, c.kernel_id, self._shifting_coefficient_h, self._surface_divergence,
                r.shifting_velocity, r.position_divergence)
        return r

    def _awake_body_particles(self, state: ParticleState, awake: np.ndarray) -> np.ndarray:
        """awake_body_particles, kept while the state's rows and the awake
        set stay the same (bodies wake and sleep seldom; the scan is two
        passes over every particle)."""
        awake_bytes = awake.tobytes()
        if not state.same_rows(self._awake_rows) or self._awake_bytes != awake_bytes:
            self._awake_indices = awake_body_particles(state.kind, state.group, awake)
            self._awake_rows, self._awake_bytes = state.rows_mark(), awake_bytes
        return self._awake_indices

    def restore_pair_list(self, state: ParticleState, position_at_build: np.ndarray, cells: CellList) -> None:
        """The pair list a checkpointed run had, from the positions it was
        built from and their grid: a continued run takes its pairs in the
        same order, bit for bit."""
        self.pair_list.build(state, cells, position_at_build)
        self._list_passes = self._pair_list_passes(cells, state.kind)

    def _pair_list_passes(self, cells: CellList, kind: np.ndarray) -> list[np.ndarray]:
        # copies: the tasks array is the cell scan's too, refilled by each call of _passes
        return [tasks.copy() for tasks in self._passes(cells, kind, self.pair_list.reach)]

    def _passes(self, cells: CellList, kind: np.ndarray, reach: int | None = None) -> list[np.ndarray]:
        """The pair loop's tasks, rows (first, end, partner_from, partner_end)
        of positions in the cell order: particles first..end take their
        pairs with the later particles at partner_from..partner_end. The
        first pass gives each thread a run of the order (equal work: fluid
        particles, and half as much for boundary ones in wet cells; the dry
        walls cost nothing) and the pairs inside it;
        the second the pairs that cross from a run into the next, taken by
        the tail of the earlier run, whose later neighbours end before the
        cell `span` after its last particle's. No two tasks of a pass write
        one particle's row; where a run is too short for that, the crossing
        pairs go one task at a time. reach: the cells on each side that
        hold a particle's neighbours (the grid's own by default; more for
        the pair list's support + skin)."""
        chunks = max(1, min(self.work_chunks or numba.get_num_threads(), len(cells.order)))
        if self._tasks is None or len(self._tasks) != 2 * chunks - 1:
            self._tasks = np.empty((2 * chunks - 1, 4), dtype=np.int64)
        inside, crossing = self._tasks[:chunks], self._tasks[chunks:]
        disjoint = fill_tasks(cells.order, kind, cells.cell_start, cells.cell_of, cells.wet, cells.shape,
                              cells.reach if reach is None else reach, inside, crossing)
        if chunks == 1:
            return [inside]
        if disjoint:
            return [inside, crossing]
        return [inside] + [crossing[i:i + 1] for i in range(len(crossing))]


@njit(cache=True)
def fill_tasks(order, kind, cell_start, cell_of, wet, shape, reach, inside, crossing):
    """FluidRates._passes' two passes of tasks (chunks and chunks - 1 rows of
    first, end, partner_from, partner_end); returns whether the crossing
    tasks write disjoint rows, so that they can run at once."""
    chunks = inside.shape[0]
    bounds = np.empty(chunks + 1, dtype=np.int64)
    work_balanced_bounds(order, kind, cell_of, wet, bounds)
    for t in range(chunks):
        inside[t, 0] = bounds[t]
        inside[t, 1] = bounds[t + 1]
        inside[t, 2] = 0
        inside[t, 3] = bounds[t + 1]
    # the later neighbours of a particle lie before the cell `span` after its own
    span = reach + shape[0] * ((reach if shape[1] > 1 else 0) + shape[1] * reach)
    last_cell = cell_start.shape[0] - 1
    disjoint = True
    for t in range(chunks - 1):
        end = bounds[t + 1]
        cell_after = np.int64(cell_of[order[end]])
        cell_before = np.int64(cell_of[order[end - 1]])
        crossing[t, 0] = max(cell_start[max(cell_after - span, 0)], bounds[t])      # the run's tail
        crossing[t, 1] = end
        crossing[t, 2] = end
        crossing[t, 3] = cell_start[min(cell_before + span + 1, last_cell)]
        if t > 0 and crossing[t - 1, 3] > crossing[t, 0]:
            disjoint = False
    return disjoint


@njit(cache=True)
def work_balanced_bounds(order, kind, cell_of, wet, bounds):
    """bounds (chunks + 1): runs of the cell order holding equal work, each
    at least one particle long (equal particle counts where there is no
    fluid). A fluid particle counts 2, a boundary particle in a wet cell 1
    (its pairs are with fluid only, about half its neighbours), a dry one 0.
    In the 3D bench dam breaks, on 2 threads, the slower run took 1.06x
    (small) and 1.00x (medium) the mean; fluid alone left the run with the
    floor at 1.13x and 1.04x, and wet walls counted as fluid gave 1.17x and
    1.04x the other way."""
    n = order.shape[0]
    chunks = bounds.shape[0] - 1
    total = 0
    for k in range(n):
        total += _work(order[k], kind, cell_of, wet)
    bounds[0] = 0
    seen = 0
    t = 1
    for k in range(n):
        seen += _work(order[k], kind, cell_of, wet)
        while t < chunks and (seen * chunks >= total * t if total > 0 else (k + 1) * chunks >= n * t):
            bounds[t] = k + 1
            t += 1
    bounds[chunks] = n
    for t in range(1, chunks):           # no empty run
        bounds[t] = min(max(bounds[t], bounds[t - 1] + 1), n - (chunks - t))


@njit(cache=True, inline="always")
def _work(a, kind, cell_of, wet):
    """work_balanced_bounds' weight of particle a."""
    if kind[a] == FLUID:
        return 2
    return 1 if wet[cell_of[a]] else 0


@njit(cache=True, inline="always")
def interacts(a, kind, group, body_awake, wet, cell_of):
    """Whether particle a has anything to sum: fluid, an awake body particle
    (which also touches walls and other bodies), or a boundary particle with
    fluid within reach. A dry wall particle does not (boundary pairs do not
    interact)."""
    if kind[a] == FLUID or is_awake_body(a, kind, group, body_awake):
        return True
    return wet[cell_of[a]]


@njit(cache=True, inline="always")
def is_awake_body(a, kind, group, body_awake):
    """A body particle of an awake body (a group past body_awake's end counts as awake)."""
    return kind[a] == BODY and (group[a] >= body_awake.shape[0] or body_awake[group[a]])


@njit(cache=True)
def awake_body_particles(kind, group, body_awake):
    """Indices of the particles that is_awake_body takes."""
    count = 0
    for a in range(kind.shape[0]):
        if is_awake_body(a, kind, group, body_awake):
            count += 1
    indices = np.empty(count, dtype=np.int64)
    count = 0
    for a in range(kind.shape[0]):
        if is_awake_body(a, kind, group, body_awake):
            indices[count] = a
            count += 1
    return indices


@njit(cache=True, parallel=True)
def zero_rates(acceleration, density_rate, xsph_sum, signal_speed, contact_acceleration):
    for i in prange(density_rate.shape[0]):
        for d in range(3):
            acceleration[i, d] = 0.0
            xsph_sum[i, d] = 0.0
        density_rate[i] = 0.0
        signal_speed[i] = 0.0                              # max |mu| until finish_rates
        if contact_acceleration.shape[0] > 0:
            for d in range(3):
                contact_acceleration[i, d] = 0.0


@njit(cache=True, inline="always")
def pair_coefficient(mu_ab, pressure_a, density_a, sound_a, tensile_a, pressure_b, density_b, w_ab, alpha,
                     tensile_inverse_w_dp, rho0, c0, gamma):
    """The momentum equation's pair coefficient, symmetric in a and b: Eq. 5's
    pressure term, Eq. 6's viscosity where the pair approaches (c_b only then),
    and Monaghan's tensile term where it is on (tensile_a its R_a)."""
    coefficient = pressure_coefficient(pressure_a, density_a, pressure_b, density_b)
    if mu_ab < 0.0 and alpha > 0.0:
        coefficient += monaghan_pi(mu_ab, sound_a, sound_speed(density_b, rho0, c0, gamma), density_a, density_b,
                                   alpha)
    if tensile_inverse_w_dp > 0.0:
        coefficient += tensile_term(tensile_a, artificial_pressure(pressure_b, density_b), w_ab * tensile_inverse_w_dp)
    return coefficient


@njit(cache=True, parallel=True, fastmath=True)
def pair_rates(position, velocity, density, mass, kind,
               cell_start, order, cell_of, shape, reach, origin, cell_size, wet, tasks,
               partners, partner_counts, h, support, alpha_d, kernel_id, eta2, alpha_visc, alpha_visc_wall, laminar_nu,
               tensile_inverse_w_dp, diffusion_id, delta_h_c0, rho0, tait_b, gamma, c0, gravity, y_axis,
               acceleration, density_rate, xsph_sum, signal_speed):
    """Adds each pair with fluid in it of one pass of tasks
    (FluidRates._passes) once, into both particles' rows: a task's particles
    take their neighbours later in the cell order within the task's partner
    range: from the later half of their cells, or, where partners is given,
    from their rows of a fsi.sph.pair_list.PairList (`order` then the list's
    own, and the grid's arrays unused).
    partners, laminar_nu and diffusion_id are None where unused, and the
    loop is compiled without them; y_axis is None in a 2D run, whose
    particles all lie at y = 0 with no y velocity, and the loop is compiled
    without the y components (12-14 % of a 2D loop)."""
    support2 = support * support
    inverse_h = 1.0 / h
    tensile_on = tensile_inverse_w_dp > 0.0
    reach_y = reach if shape[1] > 1 else 0                 # a 2D grid is one cell deep in y
    row_width = 2 * reach_y + 1
    # the later half of a particle's cells: its own row on, in rows of x-neighbouring cells
    rows = 1 if partners is not None else (reach + 1) * row_width
    inverse_cell_size = 1.0 / cell_size
    radius_cells = support * inverse_cell_size
    for t in prange(tasks.shape[0]):
        partner_from = tasks[t, 2]
        partner_end = tasks[t, 3]
        for ka in range(tasks[t, 0], tasks[t, 1]):
            a = order[ka]
            fluid_a = kind[a] == FLUID
            if partners is not None:
                if partner_counts[ka] == 0:
                    continue
            elif not (fluid_a or wet[cell_of[a]]):
                continue                                  # a dry boundary particle: no fluid pair
            xa = position[a, 0]
            ya = position[a, 1]
            za = position[a, 2]
            offset_x, offset_y, offset_z = offset_in_cell(xa, ya, za, origin, inverse_cell_size, shape, cell_of[a])
            # single-precision state, double arithmetic (fsi.sph.particles.ParticleState)
            vxa = float(velocity[a, 0])
            vya = float(velocity[a, 1])
            vza = float(velocity[a, 2])
            rho_a = float(density[a])
            m_a = float(mass[a])
            p_a = tait_pressure(rho_a, rho0, tait_b, gamma)      # Eq. 8, from the density: no array kept
            c_a = sound_speed(rho_a, rho0, c0, gamma)
            tensile_a = artificial_pressure(p_a, rho_a) if tensile_on else 0.0
            ax = 0.0
            ay = 0.0
            az = 0.0
            drho = 0.0
            sx = 0.0
            sy = 0.0
            sz = 0.0
            mu_max = 0.0
            for row in range(rows):
                if partners is not None:
                    first = 0
                    stop = partner_counts[ka]
                else:
                    dz = row // row_width
                    dy = row % row_width - reach_y
                    if dz == 0 and dy < 0:
                        continue                              # earlier rows of its own layer
                    start, end = clipped_row_range(cell_start, shape, cell_of[a], offset_x, offset_y, offset_z,
                                                   dy, dz, reach, radius_cells)
                    # its own pairs only: with later particles, in the task's partner range
                    first = max(start, ka + 1, partner_from)
                    stop = min(end, partner_end)
                for k in range(first, stop):
                    if partners is not None:
                        kb = partners[ka, k]                  # rising: the task's range is one stretch
                        if kb < partner_from:
                            continue
                        if kb >= partner_end:
                            break
                        b = order[kb]
                    else:
                        b = order[k]
                        # boundary pairs do not interact (the list holds none); before the distance,
                        # since a boundary particle's candidates are mostly boundary too
                        if not fluid_a and kind[b] != FLUID:
                            continue
                    # the distance first: most candidates of the cells are beyond the support
                    rx = xa - position[b, 0]
                    ry = ya - position[b, 1] if y_axis is not None else 0.0
                    rz = za - position[b, 2]
                    r2 = rx * rx + ry * ry + rz * rz
                    if r2 >= support2 or r2 < 1e-24:      # outside the support, or on top of a
                        continue
                    fluid_b = kind[b] == FLUID
                    r = math.sqrt(r2)
                    w_ab, factor = kernel_and_gradient(r, inverse_h, alpha_d, kernel_id)
                    gx = factor * rx
                    gy = factor * ry
                    gz = factor * rz
                    vx = vxa - velocity[b, 0]
                    vy = vya - velocity[b, 1] if y_axis is not None else 0.0
                    vz = vza - velocity[b, 2]
                    m_b = float(mass[b])
                    rho_b = float(density[b])
                    v_dot_g = vx * gx + vy * gy + vz * gz      # the same from b's side: v_ba . grad_b W_ba
                    mu_ab = mu(vx * rx + vy * ry + vz * rz, r2, h, eta2)
                    mu_max = max(mu_max, abs(mu_ab))
                    coefficient = pair_coefficient(mu_ab, p_a, rho_a, c_a, tensile_a,
                                                   tait_pressure(rho_b, rho0, tait_b, gamma), rho_b, w_ab,
                                                   alpha_visc if fluid_a and fluid_b else alpha_visc_wall,
                                                   tensile_inverse_w_dp, rho0, c0, gamma)
                    # Eq. 5 and Eq. 7 (continuity); b's sums: grad_b W_ba = -g, v_ba = -v
                    ax -= m_b * coefficient * gx
                    ay -= m_b * coefficient * gy
                    az -= m_b * coefficient * gz
                    bx = m_a * coefficient * gx
                    by = m_a * coefficient * gy
                    bz = m_a * coefficient * gz
                    drho += continuity_contribution(m_b, v_dot_g)
                    drho_b = continuity_contribution(m_a, v_dot_g)
                    if laminar_nu is not None:
                        # Lo & Shao (2002) laminar viscosity, fluid-fluid and fluid-wall
                        lam = laminar_factor(laminar_nu, rx * gx + ry * gy + rz * gz, rho_a, rho_b, r2, eta2)
                        ax += m_b * lam * vx
                        ay += m_b * lam * vy
                        az += m_b * lam * vz
                        bx -= m_a * lam * vx
                        by -= m_a * lam * vy
                        bz -= m_a * lam * vz
                    if fluid_a and fluid_b:
                        # Eq. 9 (XSPH): sum m_b / rhobar v_ba W; W / rhobar is the same for both
                        weight = xsph_weight(1.0, rho_a, rho_b, w_ab)
                        sx -= m_b * weight * vx
                        sy -= m_b * weight * vy
                        sz -= m_b * weight * vz
                        xsph_sum[b, 0] += m_a * weight * vx
                        if y_axis is not None:
                            xsph_sum[b, 1] += m_a * weight * vy
                        xsph_sum[b, 2] += m_a * weight * vz
                        if diffusion_id is not None:
                            g_dot_r = gravity[0] * rx + gravity[1] * ry + gravity[2] * rz
                            r_dot_g = rx * gx + ry * gy + rz * gz
                            psi = diffusion.density_difference(diffusion_id, rho_a, rho_b, g_dot_r,
                                                               rho0, tait_b, gamma)
                            drho += diffusion.diffusion_contribution(delta_h_c0, psi, r_dot_g, r2, eta2, m_b, rho_b)
                            psi_b = diffusion.density_difference(diffusion_id, rho_b, rho_a, -g_dot_r,
                                                                 rho0, tait_b, gamma)
                            drho_b += diffusion.diffusion_contribution(delta_h_c0, psi_b, r_dot_g, r2, eta2,
                                                                       m_a, rho_a)
                    acceleration[b, 0] += bx
                    if y_axis is not None:
                        acceleration[b, 1] += by
                    acceleration[b, 2] += bz
                    density_rate[b] += drho_b
                    signal_speed[b] = max(signal_speed[b], abs(mu_ab))
            acceleration[a, 0] += ax
            acceleration[a, 1] += ay
            acceleration[a, 2] += az
            density_rate[a] += drho
            xsph_sum[a, 0] += sx
            xsph_sum[a, 1] += sy
            xsph_sum[a, 2] += sz
            signal_speed[a] = max(signal_speed[a], mu_max)


@njit(cache=True, parallel=True, fastmath=True)
def contact_rates(awake_body_particles, position, velocity, density, mass, kind, group,
                  cell_start, order, cell_of, shape, reach, origin, cell_size, h, support, alpha_d, kernel_id, eta2,
                  alpha_contact, tensile_inverse_w_dp, rho0, tait_b, gamma, c0, density_rate, signal_speed,
                  contact_acceleration):
    """DBC contact of awake body particles with the walls and the other
    bodies, each body particle's own sum over all its cells (the wall feels
    no reaction; it does not move): the continuity, pressure and viscosity
    terms of the fluid pairs, as floating particles feel the walls in
    DualSPHysics. Sets contact_acceleration and adds to density_rate and
    signal_speed after the fluid pairs."""
    support2 = support * support
    inverse_h = 1.0 / h
    reach_y = reach if shape[1] > 1 else 0
    inverse_cell_size = 1.0 / cell_size
    radius_cells = support * inverse_cell_size
    for i in prange(awake_body_particles.shape[0]):
        a = awake_body_particles[i]
        xa = position[a, 0]
        ya = position[a, 1]
        za = position[a, 2]
        offset_x, offset_y, offset_z = offset_in_cell(xa, ya, za, origin, inverse_cell_size, shape, cell_of[a])
        vxa = float(velocity[a, 0])
        vya = float(velocity[a, 1])
        vza = float(velocity[a, 2])
        rho_a = float(density[a])
        p_a = tait_pressure(rho_a, rho0, tait_b, gamma)
        c_a = sound_speed(rho_a, rho0, c0, gamma)
        tensile_a = artificial_pressure(p_a, rho_a) if tensile_inverse_w_dp > 0.0 else 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        drho = 0.0
        mu_max = 0.0
        for dz in range(-reach, reach + 1):
            for dy in range(-reach_y, reach_y + 1):
                start, end = clipped_row_range(cell_start, shape, cell_of[a], offset_x, offset_y, offset_z,
                                               dy, dz, reach, radius_cells)
                for k in range(start, end):
                    b = order[k]
                    if kind[b] == FLUID or (kind[b] == BODY and group[b] == group[a]):
                        continue                      # the fluid's pairs are pair_rates'; its own body none
                    rx = xa - position[b, 0]
                    ry = ya - position[b, 1]
                    rz = za - position[b, 2]
                    r2 = rx * rx + ry * ry + rz * rz
                    if r2 >= support2 or r2 < 1e-24:
                        continue
                    w_ab, factor = kernel_and_gradient(math.sqrt(r2), inverse_h, alpha_d, kernel_id)
                    gx = factor * rx
                    gy = factor * ry
                    gz = factor * rz
                    vx = vxa
                    vy = vya
                    vz = vza
                    if kind[b] != FIXED:
                        # a fixed wall's own velocity is zero: under free-slip mDBC its `velocity`
                        # is the fluid's mirrored (fsi.sph.terms.mdbc), which only fluid pairs are to see
                        vx -= velocity[b, 0]
                        vy -= velocity[b, 1]
                        vz -= velocity[b, 2]
                    m_b = float(mass[b])
                    rho_b = float(density[b])
                    mu_ab = mu(vx * rx + vy * ry + vz * rz, r2, h, eta2)
                    mu_max = max(mu_max, abs(mu_ab))
                    coefficient = pair_coefficient(mu_ab, p_a, rho_a, c_a, tensile_a,
                                                   tait_pressure(rho_b, rho0, tait_b, gamma), rho_b, w_ab,
                                                   alpha_contact, tensile_inverse_w_dp, rho0, c0, gamma)
                    drho += continuity_contribution(m_b, vx * gx + vy * gy + vz * gz)
                    cx -= m_b * coefficient * gx
                    cy -= m_b * coefficient * gy
                    cz -= m_b * coefficient * gz
        contact_acceleration[a, 0] = cx
        contact_acceleration[a, 1] = cy
        contact_acceleration[a, 2] = cz
        density_rate[a] += drho
        signal_speed[a] = max(signal_speed[a], mu_max)


@njit(cache=True, parallel=True)
def finish_rates(kind, group, body_awake, density, cell_of, wet, rho0, c0, gamma, gravity,
                 xsph_eps, acceleration, xsph_velocity, signal_speed):
    """Gravity (fluid), eps of XSPH, and the sound speed added to max |mu|
    (0 for a dry wall particle, which interacts with nothing and has no part
    in the time step)."""
    for a in prange(kind.shape[0]):
        if kind[a] == FLUID:
            for d in range(3):
                acceleration[a, d] += gravity[d]
        for d in range(3):
            xsph_velocity[a, d] *= xsph_eps
        if interacts(a, kind, group, body_awake, wet, cell_of):
            signal_speed[a] += sound_speed(float(density[a]), rho0, c0, gamma)
