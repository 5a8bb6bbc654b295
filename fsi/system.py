"""The simulation loop: one `step()` is the pipeline
neighbours -> fluid rates (and boundary forces) -> time step -> integrate
fluid -> body wrenches -> backend step -> boundary kinematics -> filters ->
guards.

The body wrench is taken from the last rates the fluid update used: those at
t for Verlet, at t + dt/2 for symplectic, whose midpoint evaluation sees free
bodies still at their pose at t (prescribed groups at t + dt/2), an
O(V dt / 2) offset, far below dp. Either way fluid and bodies receive equal
and opposite impulses."""
from __future__ import annotations

import time as wallclock
from dataclasses import dataclass, field

import numpy as np

from fsi.build.case import Case
from fsi.config import GuardLimits, RunControl, WallTreatment
from fsi.sph.ghost_list import GhostList
from fsi.sph.guards import (SimulationBlowUp, check_bodies, check_state, check_time_step, container_table,
                            exclude_out_of_band_fluid, fluid_inside_walls, needs_attention, remove_escaped_fluid)
from fsi.sph.integrators import make_integrator
from fsi.memory import release_freed_memory
from fsi.bodies.backends import DEFAULT_BACKEND, make_adapter
from fsi.bodies.types import RigidBodyAdapter
from fsi.bodies.coupling import BodyCoupling
from fsi.bodies.flooding import gauge_columns, outside_level
from fsi.bodies.rotation import to_matrix
from fsi.sph.interpolation import GAUGE_STEP, free_surface_elevation
from fsi.sph.neighbors import CellList, GridStorage
from fsi.sph.particles import ParticleState
from fsi.sph.periodic import PeriodicImages, bodies_near_faces, wrap_fluid
from fsi.sph.open_boundary import OpenBoundaries
from fsi.build.preflight import check_case
from fsi.sph.rates import PAIR_LIST_SKIN, FluidRates, Rates
from fsi.sph.terms.damping import apply_damping
from fsi.sph.terms.mdbc import apply_mdbc
from fsi.sph.terms.shepard import apply_shepard
from fsi.sph.timestep import stable_time_step


@dataclass
class StepTimings:
    """Wall-clock seconds spent per phase, summed over the run."""

    neighbours: float = 0.0
    fluid_forces: float = 0.0
    integration: float = 0.0
    coupling: float = 0.0
    output: float = 0.0
    open_boundaries: float = 0.0      # inlets and outlets: imposing, moving and converting their buffers

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class RunSummary:
    steps: int
    sim_time_s: float
    wall_s: float
    removed_fluid: int
    status: str = "completed"
    excluded_fluid: int = 0
    blow_up: str | None = None
    leaked_fluid: int = 0             # fluid particles found inside a tank's walls
    extra: dict = field(default_factory=dict)


class Simulation:
    """Owns the particle state of one case and advances it in time."""

    #: physical reordering by cell, for memory locality in the pair loops
    reorder_every_steps = 20
    #: cells per kernel support in the step's grid (fsi.sph.neighbors), by dimension. Measured on
    #: the bench dam breaks: cells of h make the 3D pair loop 14 % faster; in 2D the extra
    #: rows cost more than the fewer candidates save
    cell_reach = {2: 1, 3: 2}

    def __init__(self, case: Case, guards: GuardLimits | None = None, adapter: RigidBodyAdapter | str | None = None,
                 check_inputs: bool = True, device: str = "cpu"):
        """adapter: a backend instance or name for the case's free bodies
        (default: the built-in one, when the case has bodies). check_inputs:
        refuse, before any compute, a case that fsi.build.preflight finds wrong
        (off only to demonstrate what such a case does when run). device:
        "cpu", or "gpu" (fsi.sph.gpu: the particles stepped in device memory;
        what it does not run yet is refused here)."""
        from fsi.sph.gpu import check_device
        check_device(device)
        if device == "gpu":                      # what the GPU path does not run, before any other check
            from fsi.sph.gpu.stepper import refuse_unsupported
            refuse_unsupported(case)
        if check_inputs:
            check_case(case)
        self.case = case
        self.parameters = case.parameters
        self.state: ParticleState = case.state
        self.guards = guards or GuardLimits()
        #: periodic images (fsi.sph.periodic), None in a case without periodic axes. A band of the
        #: support and a little more: the symplectic midpoint leaves particles up to v dt / 2 past a face
        self.periodic = PeriodicImages(case.periodic, 1.05 * self.parameters.support_radius_m) \
            if case.periodic else None
        #: inlet and outlet buffers (fsi.sph.open_boundary), None in a closed case
        self.open_boundaries = OpenBoundaries(case.open_boundaries, self.parameters, self.state) \
            if case.open_boundaries else None
        # no pair list across a period: the images are made anew at every evaluation
        self.fluid_rates = FluidRates(self.parameters, pair_list=not case.periodic)
        #: the fluid around the fixed walls' mDBC ghost nodes (fsi.sph.ghost_list), with the skin
        #: whose crossing re-sorts the state (half the pair list's), so that it is built at each
        #: re-sort and not between; none across a period, where the images are made anew, nor
        #: with open boundaries, whose buffer particles turn into fluid between builds
        self.ghost_list = GhostList(self.parameters.support_radius_m,
                                    0.5 * PAIR_LIST_SKIN * self.parameters.support_radius_m,
                                    self.parameters.smoothing_length_m) \
            if self.parameters.wall_treatment is WallTreatment.MDBC and not case.periodic \
            and not case.open_boundaries else None
        self.integrator = make_integrator(self.parameters)
        self.time_s = 0.0
        self.step_count = 0
        self.removed_fluid = 0          # fluid particles that left the domain
        self.excluded_fluid = 0         # fluid particles dropped for leaving the density band
        #: one entry per step that excluded particles: time_s, identity, position_m, density_kg_m3
        self.excluded_log: list[dict] = []
        #: identities of the fluid particles ever found inside a tank's walls (leaks)
        self.leaked_identities: set[int] = set()
        self.initial_fluid = int(self.state.fluid.sum())
        self.last_dt = 0.0
        #: simulated time of the next particle frame (None until a run with output starts)
        self.next_output_s: float | None = None
        self.timings = StepTimings()
        self.cells: CellList | None = None
        self._grid_storage = GridStorage()     # the step's grid is rebuilt into the same arrays
        self._shepard_work = None               # what the Shepard filter filters into, kept
        self.rates: Rates | None = None
        if not case.bodies:
            adapter = None           # nothing for a backend to move
        elif adapter is None or isinstance(adapter, str):
            adapter = make_adapter(adapter or DEFAULT_BACKEND, gravity_m_s2=self.parameters.gravity_m_s2)
        self._containers = container_table(case.containers)
        #: motions that read the fluid (fsi.bodies.absorption.AbsorbingPiston): body group -> motion
        self.absorbers = {group: motion for group, motion in case.motions.items() if hasattr(motion, "observe")}
        for motion in self.absorbers.values():
            motion.reset()                   # a fresh run starts uncorrected
        self.coupling = BodyCoupling(case, adapter)
        self.coupling.place_boundaries(self.state, 0.0)
        self.device = device
        #: the GPU path's device state (fsi.sph.gpu.stepper), None on the CPU
        self.device_stepper = None
        #: on the GPU, the state (and rates) come back to the host and the guards run every this many
        #: steps (0: only at synchronise()); 1 keeps `state` current for every reader
        self.host_state_every_steps = 1
        if device == "gpu":
            from fsi.sph.gpu.stepper import DeviceStepper
            self.device_stepper = DeviceStepper(case)
        release_freed_memory()           # what building the case left in the heap

    # -- the pipeline -------------------------------------------------------
    def step(self) -> float:
        """Advance one time step; returns dt [s]."""
        if self.device_stepper is not None:
            return self._step_on_device()
        self._reorder_if_due()                                              # memory locality
        rates = self.evaluate(self.state, self.time_s)                      # neighbours + fluid rates
        dt = stable_time_step(self.parameters, self.state, rates)           # CFL / force / viscous
        check_time_step(dt, self.guards, self.step_count, self.time_s)
        self._timed("integration", self.integrator.advance, self.state, rates, self.time_s, dt, self.evaluate)
        if self.case.damping_zones:                                         # passive absorption
            self._timed("integration", apply_damping, self.state, self.case.damping_zones, dt)
        if self.periodic is not None:                                       # back through the seam
            self._timed("integration", wrap_fluid, self.state, self.case.periodic)
        # the coupling's two calls: the bodies advanced once, with wrenches from the
        # rates the fluid update used last (t, or t + dt/2 for symplectic), then
        # the boundary particles placed from the states that step read
        levels = self._timed("coupling", self._outside_levels) if self.coupling.flooding else None
        self._timed("coupling", self.coupling.advance, self.state, self.rates, dt, levels)          # Eq. 14, backend
        if self.absorbers:                                                  # active absorption at paddles
            self._timed("coupling", self._absorb, self.time_s + dt, dt)
        self._timed("coupling", self.coupling.place_boundaries, self.state, self.time_s + dt)       # Eq. 15
        if self.open_boundaries is not None:                                # buffers moved, crossings converted
            if self._timed("open_boundaries", self.open_boundaries.advance, self.state, self.time_s + dt, dt):
                self.cells = self.rates = None     # rows added or removed
        self._filter_density()                                              # Shepard every M steps
        self.time_s += dt
        self.step_count += 1
        self.last_dt = dt
        self._guard()                                                       # blow-up and leaks
        return dt

    def _step_on_device(self) -> float:
        dt = self._timed("fluid_forces", self.device_stepper.step)
        check_time_step(dt, self.guards, self.step_count, self.time_s)
        self.time_s += dt
        self.step_count += 1
        self.last_dt = dt
        every = self.host_state_every_steps
        if every and self.step_count % every == 0:
            self.synchronise()
        return dt

    def synchronise(self) -> None:
        """On the GPU: the device's state and last rates into `state` and
        `rates`, then the guards (rows they remove are removed on the device
        too). Nothing on the CPU, whose state is always current."""
        if self.device_stepper is None:
            return
        self._timed("output", self.device_stepper.copy_to, self.state)
        if self.rates is None or len(self.rates.density_rate) != self.state.count:
            self.rates = Rates.empty(self.state.count, bodies=False, shifting=False)
        self.device_stepper.rates_to(self.rates)
        rows = self.state.count
        self._guard()
        if self.state.count != rows:
            self.device_stepper.upload(self.state)
            self.rates = None

    def evaluate(self, state: ParticleState, time_s: float) -> Rates:
        """Neighbour search and all pair terms for `state` at `time_s`."""
        self.coupling.place_boundaries(state, time_s)
        seen = self._with_images(state)          # the state itself unless periodic
        self._timed("neighbours", self._update_neighbours, seen)
        self._timed("coupling", self.coupling.wake_bodies, seen, self.cells, self.parameters.support_radius_m,
                    time_s)
        if self.open_boundaries is not None:     # the buffers' imposed and extrapolated values
            self._timed("open_boundaries", self.open_boundaries.impose, seen, self.cells, self.fluid_rates.constants,
                        self.parameters.dim, time_s)
        if self.parameters.wall_treatment is WallTreatment.MDBC:
            self._timed("fluid_forces", self._fit_walls, seen)
            if seen is not state:                # the walls' extrapolated values, on the state and the images
                self.periodic.copy_back(seen, state, ("density", "velocity"))
                self.periodic.refresh(seen, state.count)
        rates = self._timed("fluid_forces", self.fluid_rates, seen, self.cells, self.coupling.awake,
                            self.coupling.particle_contact)
        self.rates = rates if seen is state else rates.head(state.count)
        return self.rates

    def _fit_walls(self, seen: ParticleState) -> None:
        """mDBC's wall values on `seen`, with the ghost list where the case
        has one (never across a period, where `seen` holds images)."""
        ghost_rows = self.ghost_list.update(seen, self.cells) if self.ghost_list is not None else None
        apply_mdbc(seen, self.cells, self.fluid_rates.constants, self.parameters.dim, self.parameters.mdbc_slip,
                   ghost_rows)

    def _absorb(self, time_s: float, dt: float) -> None:
        """Each absorbing paddle reads the elevation in front of its face
        (on the step's grid, as a wave gauge reads it: fsi.sph.interpolation)
        and corrects its motion to time_s."""
        bottom, top = np.array([self.case.domain.lower_m[2]]), np.array([self.case.domain.upper_m[2]])
        for motion in self.absorbers.values():
            column = np.array([[motion.gauge_x_m(time_s - dt), 0.0]])
            elevation = free_surface_elevation(self.state, self.cells, self.fluid_rates.constants, column,
                                               bottom, top, GAUGE_STEP * self.parameters.particle_spacing_m)
            motion.observe(float(elevation[0]) - motion.level_m(), time_s, dt)

    def _outside_levels(self) -> dict[int, float]:
        """The water level [m above its ground plane] around each awake
        flooding body (fsi.bodies.flooding), read as a wave gauge reads it
        at the body's gauge points, on this step's grid."""
        levels = {}
        for i in self.coupling.flooding:
            if not self.coupling.awake[i]:
                continue
            interior = self.case.bodies[i].flooding
            body = self.coupling.states[i]
            columns = gauge_columns(interior, body.position_m, to_matrix(body.orientation_wxyz))
            # from just over the roof down to the ground: above the roof the table holds anyway
            ground = body.position_m[2] - interior.ground_below_centre_m
            bottom = np.full(len(columns), ground)
            top = np.full(len(columns), ground + interior.heights_m[-1] + self.parameters.support_radius_m)
            surface = free_surface_elevation(self.state, self.cells, self.fluid_rates.constants, columns, bottom, top,
                                             GAUGE_STEP * self.parameters.particle_spacing_m)
            levels[i] = outside_level(interior, surface, body.position_m[2])
        return levels

    def _with_images(self, state: ParticleState) -> ParticleState:
        """`state` with its periodic images after its rows (fsi.sph.periodic);
        `state` itself in a case without periodic axes."""
        if self.periodic is None:
            return state
        return self._timed("neighbours", self.periodic.extend, state)

    # -- pieces of the pipeline ---------------------------------------------
    def neighbour_grid(self, state: ParticleState, storage: GridStorage | None = None,
                       position: np.ndarray | None = None) -> CellList:
        """The step's neighbour grid for `state` (cells of the support /
        cell_reach for this dimension), in new arrays unless `storage` is
        given; of its particles at `position` where that is given."""
        return CellList.build(state.position if position is None else position, self.parameters.support_radius_m,
                              state.kind, self.cell_reach[self.parameters.dim], storage)

    def _update_neighbours(self, state: ParticleState | None = None) -> None:
        state = state if state is not None else self.state
        # into the arrays of the last grid, which nothing holds on to: no allocation in the step
        self.cells = self.neighbour_grid(state, self._grid_storage)

    def _reorder_if_due(self) -> None:
        """Sort particles by cell; only between steps, never inside one. With
        a pair list (2D), when the list is to be found anew anyway: until then
        its pairs, and so the pair loop's memory accesses, stay the same."""
        pair_list = self.fluid_rates.pair_list
        if pair_list.stale(self.state) if pair_list is not None else self.step_count % self.reorder_every_steps == 0:
            self._update_neighbours()
            self.state.permute(self.cells.order)

    def _filter_density(self) -> None:
        every = self.parameters.shepard_every_steps
        if every and (self.step_count + 1) % every == 0:
            def run():
                seen = self._with_images(self.state)
                self._update_neighbours(seen)
                self._shepard_work = apply_shepard(seen, self.cells, self.fluid_rates.constants,
                                                   self._shepard_work)              # and the Verlet history
                if seen is not self.state:
                    self.periodic.copy_back(seen, self.state, ("density", "density_previous"))
                    self.cells = None                # a grid of the images, not of the state
            self._timed("fluid_forces", run)

    @property
    def leaked_fluid(self) -> int:
        """Fluid particles that have been inside a tank's walls (fsi.sph.guards.Container)."""
        return len(self.leaked_identities)

    def _guard(self) -> None:
        p = self.parameters
        # one fused pass; the detailed checks run only where it found something
        if needs_attention(self.state, p.reference_density_kg_m3, self.guards, self.case.domain,
                           self._containers, p.particle_spacing_m, p.dim):
            self._check_fluid()
        if self.periodic is not None and self.coupling.body_count:
            near = bodies_near_faces(self.case.periodic, self.state, self.parameters.support_radius_m)
            if len(near):
                raise SimulationBlowUp(f"body {self.coupling.specs[int(near[0])].name!r} reached a periodic face: "
                                       "a body crossing a periodic boundary is not supported", self.step_count,
                                       self.time_s)
        if self.coupling.body_count:
            check_bodies([s.name for s in self.coupling.specs], self.coupling.states, self.case.domain,
                         self.step_count, self.time_s)

    def _check_fluid(self) -> None:
        """Leaks recorded, escaped fluid removed, out-of-band fluid excluded,
        then non-finite values or a density out of band stop the run."""
        self.leaked_identities.update(fluid_inside_walls(self.state, self.case.containers,
                                                         self.parameters.particle_spacing_m,
                                                         self.parameters.dim).tolist())
        removed = remove_escaped_fluid(self.state, self.case.domain)
        excluded = exclude_out_of_band_fluid(self.state, self.parameters.reference_density_kg_m3, self.guards,
                                             self.excluded_fluid, self.initial_fluid, self.step_count, self.time_s)
        if excluded is not None:
            self.excluded_fluid += len(excluded["identity"])
            self.excluded_log.append({"time_s": self.time_s, **excluded})
        if removed or excluded is not None:
            self.removed_fluid += removed
            self.cells = self.rates = None     # indices have changed
        check_state(self.state, self.parameters.reference_density_kg_m3, self.guards,
                    self.step_count, self.time_s)

    def _timed(self, phase: str, function, *args):
        start = wallclock.perf_counter()
        result = function(*args)
        setattr(self.timings, phase, getattr(self.timings, phase) + wallclock.perf_counter() - start)
        return result

    # -- checkpoints ---------------------------------------------------------
    def checkpoint_scalars(self) -> dict:
        """Everything but the arrays that a restart needs (fsi.run.checkpoint)."""
        return {"time_s": self.time_s, "step_count": self.step_count, "removed_fluid": self.removed_fluid,
                "excluded_fluid": self.excluded_fluid, "initial_fluid": self.initial_fluid,
                "last_dt": self.last_dt, "next_output_s": self.next_output_s,
                "leaked_identities": sorted(self.leaked_identities),
                "open_boundaries": None if self.open_boundaries is None else self.open_boundaries.ledger.as_dict(),
                "absorbers": {str(group): motion.checkpoint() for group, motion in self.absorbers.items()},
                "integrator_steps": getattr(self.integrator, "steps_taken", None)}

    def pair_list_arrays(self) -> dict[str, np.ndarray]:
        """What a checkpoint keeps of the pair list (fsi.sph.pair_list): the
        positions it was built from, where it holds rows of the state."""
        pairs = self.fluid_rates.pair_list
        if pairs is None or not pairs.built_for(self.state):
            return {}
        return {"position_at_build_m": pairs.position_at_build}

    def restore_pair_list(self, arrays: dict[str, np.ndarray]) -> None:
        """Rebuild the pair list of pair_list_arrays (none where it kept none)."""
        if self.fluid_rates.pair_list is None or "position_at_build_m" not in arrays:
            return
        position = arrays["position_at_build_m"]
        self.fluid_rates.restore_pair_list(self.state, position, self.neighbour_grid(self.state, position=position))

    def ghost_list_arrays(self) -> dict[str, np.ndarray]:
        """What a checkpoint keeps of the mDBC ghost list (fsi.sph.ghost_list):
        the positions it was built from, where it holds rows of the state."""
        ghosts = self.ghost_list
        if ghosts is None or ghosts.stale(self.state):
            return {}
        return {"position_at_build_m": ghosts.position_at_build}

    def restore_ghost_list(self, arrays: dict[str, np.ndarray]) -> None:
        """Rebuild the ghost list of ghost_list_arrays, so that each row holds
        the fluid it held (the fit's vectorised sums group a row's terms by
        their place in it); none where it kept none: built at the first step."""
        if self.ghost_list is None or "position_at_build_m" not in arrays:
            return
        position = arrays["position_at_build_m"]
        self.ghost_list.build(self.state, self.neighbour_grid(self.state, position=position), position)

    def restore_scalars(self, scalars: dict) -> None:
        for name in ("time_s", "step_count", "removed_fluid", "excluded_fluid", "initial_fluid", "last_dt",
                     "next_output_s"):
            setattr(self, name, scalars[name])
        self.leaked_identities = set(scalars["leaked_identities"])
        if self.open_boundaries is not None and scalars.get("open_boundaries") is not None:
            for name, value in scalars["open_boundaries"].items():
                setattr(self.open_boundaries.ledger, name, value)
        for group, values in scalars.get("absorbers", {}).items():      # JSON keys are strings
            self.absorbers[int(group)].restore(values)
        if scalars["integrator_steps"] is not None:
            self.integrator.steps_taken = scalars["integrator_steps"]
        self.cells = self.rates = None

    # -- running -------------------------------------------------------------
    def run(self, control: RunControl, observers=(), writer=None, checkpointer=None) -> RunSummary:
        """Step until control.end_time_s. Each observer is called as
        observer(simulation) after every step; the writer, if any, gets
        frames every output interval; the checkpointer, if any, writes
        checkpoints when its policy says so (and one at the end). A
        simulation restored from a checkpoint continues where it stopped.
        A blow-up ends the run: the summary says why, and all output
        written so far is kept."""
        start = wallclock.perf_counter()
        steps_at_start = self.step_count
        progress = _progress_bar(control, self.time_s)
        status, blow_up = "completed", None
        writing = writer is not None and control.output_interval_s is not None
        try:
            if writing and self.next_output_s is None:
                self._timed("output", writer.write_frame, self)
                self.next_output_s = control.output_interval_s
            while self.time_s < control.end_time_s - 1e-12:
                dt = self.step()
                for observer in observers:
                    observer(self)
                if writing and self.time_s >= self.next_output_s - 1e-12:
                    self._timed("output", writer.write_frame, self)
                    self.next_output_s += control.output_interval_s
                if checkpointer is not None and checkpointer.due(self):
                    self._timed("output", checkpointer.save, self, writer)
                if progress is not None:
                    progress.update(dt)
                    elapsed = wallclock.perf_counter() - start
                    progress.set_postfix(step=self.step_count,
                                         steps_per_s=f"{(self.step_count - steps_at_start) / max(elapsed, 1e-9):.0f}",
                                         refresh=False)
            if checkpointer is not None:
                checkpointer.save(self, writer)     # the end: a later run may go on from here
        except SimulationBlowUp as error:
            status, blow_up = "blow-up", str(error)
            if writer is not None and control.output_interval_s is not None:
                # the state that failed the guard, for the post-mortem
                self._timed("output", writer.write_frame, self)
        finally:
            if progress is not None:
                progress.close()
        return RunSummary(steps=self.step_count, sim_time_s=self.time_s,
                          wall_s=wallclock.perf_counter() - start,
                          removed_fluid=self.removed_fluid, status=status, blow_up=blow_up,
                          excluded_fluid=self.excluded_fluid, leaked_fluid=self.leaked_fluid)


def _progress_bar(control: RunControl, start_s: float = 0.0):
    if not control.progress_bar:
        return None
    from tqdm import tqdm
    return tqdm(total=control.end_time_s, initial=start_s, unit="s(sim)", bar_format=
                "{l_bar}{bar}| {n:.4f}/{total:.4f} s [{elapsed}<{remaining}, {postfix}]")
