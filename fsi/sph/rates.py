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

from dataclasses import dataclass

import numpy as np
import numba

from fsi.config import SPHParameters, WallTreatment
from fsi.sph.contact_kernel import BODY, awake_body_particles, contact_rates
from fsi.sph.groups import GridArrays, ListedPairs, PairConstants, ParticleArrays, RateArrays
from fsi.sph.neighbors import CellList
from fsi.sph.pair_kernel import finish_rates, pair_rates, zero_rates
from fsi.sph.pair_list import PairList
from fsi.sph.particles import ParticleState
from fsi.sph.terms import diffusion
from fsi.sph.terms.no_penetration import COLUMNS, fill_no_penetration
from fsi.sph.terms.shifting import FREE_SURFACE_DIVERGENCE, fill_shifting_velocity
from fsi.sph.work_split import fill_tasks

__all__ = ["PAIR_LIST_SKIN", "FluidRates", "PairConstants", "Rates"]

#: the skin of the pair list (fsi.sph.pair_list) as a fraction of the support. The list is
#: found anew once a particle has moved half of it (0.14 dp at h = 1.41 dp): every 22
#: steps in the bench's 2D dam break at 6e3 particles, every 55 at 2e4. At 0.05 and 0.1
#: the 2D step cost the same to within the noise. The list holds 1.4 times the pairs within
#: the support at the start (lattice shells lie at 2.83 and 3 dp, just beyond 2h = 2.82 dp)
PAIR_LIST_SKIN = 0.1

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
    no_penetration      (N, 7) float32, mDBC walls: per fluid particle inside a
                        wall's surface the share of its motion into the wall
                        removed on each axis (0..1), signed as the wall's
                        normal out of it (3), the largest of the three, and
                        the walls' velocity m/s (3), which the integrator
                        applies (fsi.sph.terms.no_penetration); (0, 7) when off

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
    no_penetration: np.ndarray

    @classmethod
    def empty(cls, n: int, bodies: bool = True, shifting: bool = False, no_penetration: bool = False) -> "Rates":
        """bodies False: no contact accelerations kept (12 B per particle);
        shifting False: no shifting velocities or divergences (16 B);
        no_penetration False: no wall constraint (28 B)."""
        single = np.float32
        return cls(np.zeros((n, 3), single), np.zeros(n, single), np.zeros((n, 3), single), np.zeros(n, single),
                   np.zeros((n if bodies else 0, 3), single),
                   np.zeros((n if shifting else 0, 3), single), np.zeros(n if shifting else 0, single),
                   np.zeros((n if no_penetration else 0, COLUMNS), single))

    def head(self, n: int) -> "Rates":
        """The first n rows, as views (the real particles of a state with
        periodic images after them, fsi.sph.periodic); an array kept empty stays empty."""
        return Rates(*(array[:n] if len(array) else array for array in (
            self.acceleration, self.density_rate, self.xsph_velocity, self.signal_speed,
            self.contact_acceleration, self.shifting_velocity, self.position_divergence, self.no_penetration)))


class FluidRates:
    """Evaluates Rates for a state; owns its work arrays between steps."""

    def __init__(self, parameters: SPHParameters, work_chunks: int | None = None, pair_list: bool = True):
        """work_chunks: runs of the cell order the pair loop is split into,
        one per Numba thread when None. pair_list: whether the pair loop
        takes its pairs from a pair list (fsi.sph.pair_list) rather than
        scanning the cells of the grid it is given (on the 3D bench dam break
        the step is 1.3-1.4 times faster, and the list takes about 410 B per
        particle at 1e6 particles: docs/performance.md)."""
        self.parameters = parameters
        self.work_chunks = work_chunks
        self.constants = PairConstants.from_parameters(parameters)
        self._rates: Rates | None = None
        self._tasks: np.ndarray | None = None      # the pair loop's work, rows of _passes
        support = self.constants.support
        self.pair_list = PairList(support, PAIR_LIST_SKIN * support) if pair_list else None
        self._list_passes: list[np.ndarray] = []   # the tasks over the pair list's grid, found with it
        self._all_awake = np.ones(1, dtype=np.bool_)
        self._no_pressure_only = np.zeros(0, dtype=np.bool_)
        self._awake_rows: tuple | None = None      # the rows_mark and the awake set _awake_indices were found for
        self._awake_bytes = b""
        self._awake_indices = np.zeros(0, dtype=np.int64)
        # None where a term is off: Numba compiles the pair loop without it (each 5-10 % of the loop)
        self._laminar_nu = self.constants.laminar_nu if self.constants.laminar_nu > 0.0 else None
        self._diffusion_id = self.constants.diffusion_id if self.constants.diffusion_id != diffusion.NONE else None
        self._y_axis = 1 if parameters.dim == 3 else None
        self.shifting = parameters.shifting_coefficient > 0.0
        self._shifting_coefficient_h = parameters.shifting_coefficient * parameters.smoothing_length_m
        self.no_penetration = parameters.wall_treatment is WallTreatment.MDBC and parameters.mdbc_no_penetration
        surface = parameters.shifting_free_surface_divergence
        self._surface_divergence = FREE_SURFACE_DIVERGENCE[parameters.dim] if surface is None else surface

    def __call__(self, state: ParticleState, cells: CellList, body_awake: np.ndarray | None = None,
                 particle_contact: np.ndarray | None = None) -> Rates:
        """body_awake: (B,) bool per free body; an asleep body's particles are summed as dry wall.
        particle_contact: (B,) bool, the bodies whose particles meet walls and other bodies by
        DBC (RigidBodySpec.contact_by_particles; None: all); the others take the walls' pressure
        alone (contact_rates' pressure_only)."""
        n = state.count
        if self._rates is None or len(self._rates.density_rate) != n:
            self._rates = Rates.empty(n, bodies=bool(np.any(state.kind == BODY)), shifting=self.shifting,
                                      no_penetration=self.no_penetration)
        r = self._rates
        c = self.constants
        awake = self._all_awake if body_awake is None or len(body_awake) == 0 else body_awake
        zero_rates(r.acceleration, r.density_rate, r.xsph_velocity, r.signal_speed, r.contact_acceleration)
        pairs = self.pair_list
        if pairs is not None:
            if pairs.update(state, cells):
                self._list_passes = self._pair_list_passes(cells, state.kind)
            order, passes, listed = pairs.order, self._list_passes, ListedPairs.of(pairs)
        else:
            order, passes, listed = cells.order, self._passes(cells, state.kind), None
        particles, rate_arrays = ParticleArrays.of(state), RateArrays.of(r)
        cell_grid = GridArrays.of(cells)
        grid = cell_grid if pairs is None else GridArrays.of(cells, order)     # the pair list's own order
        for tasks in passes:
            pair_rates(particles, grid, tasks, listed, c, self._laminar_nu, self._diffusion_id, self._y_axis,
                       rate_arrays)
        if len(r.contact_acceleration):
            pressure_only = self._no_pressure_only if particle_contact is None else ~particle_contact
            contact_rates(self._awake_body_particles(state, awake), particles, cell_grid, c, pressure_only,
                          rate_arrays)
        finish_rates(particles, awake, cell_grid, c, rate_arrays)
        if self.shifting:
            fill_shifting_velocity(particles, cell_grid, c, 1.0 / c.h, self._shifting_coefficient_h,
                                   self._surface_divergence, r.shifting_velocity, r.position_divergence)
        if self.no_penetration:
            fill_no_penetration(particles, state.ghost_offset, cell_grid, self.parameters.particle_spacing_m,
                                r.no_penetration)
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
