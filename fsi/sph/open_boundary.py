"""Inlet and outlet buffer zones, after Tafuni, Domínguez, Vacondio & Crespo
(2018), "A versatile algorithm for the treatment of open boundary conditions
in Smoothed particle hydrodynamics GPU models", Comput. Methods Appl. Mech.
Engrg. 342:604-624 (DualSPHysics's inlet/outlet zones).

A buffer is a box of particles, at least a kernel support thick, on the far
side of an open plane. Its particles (ParticleKind.BUFFER) are seen by the
fluid as neighbours, as walls are, but their values are imposed:

inlet   velocity u(t) n prescribed (n the flow direction through the plane);
        density hydrostatic below the level h(t), prescribed or read from the
        fluid just inside the plane (Tafuni's "extrapolated" level); the
        buffer moves with u and is kept filled to h: a buffer particle that
        crosses the plane becomes fluid and a new one enters at the back of
        the buffer, one buffer thickness behind it (Tafuni Sec. 3.3).
outlet  velocity extrapolated from the fluid at the particle's mirror image
        across the plane by the first-order corrected SPH fit of mDBC
        (fsi.sph.terms.mdbc; Tafuni Eqs. 9-11), taken at the mirror point
        (zero normal gradient); density hydrostatic below the level,
        prescribed or read from the fluid next to the plane. Fluid that crosses the plane becomes
        buffer and moves with its extrapolated velocity; a buffer particle
        past the back of the zone leaves the run, and one that flows back
        across the plane is fluid again.

Every conversion is counted (OpenBoundaryLedger): the mass that became fluid
at an inlet, the mass that stopped being fluid at an outlet, so that the
run's fluid mass at any time is its start + mass in - mass out - what the
guards removed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fsi.config import ConfigError
from fsi.sph.hydrograph import Law
from fsi.sph.open_boundary_kernels import (buffer_members, clear_rows, fluid_inside_zone, highest_fluid_near_plane,
                                           impose_hydrostatic, move_inlet, move_outlet, set_ghost_offsets)
from fsi.sph.particles import FIELD_DTYPES, NO_GROUP, ParticleKind, ParticleState
from fsi.sph.terms.mdbc import extrapolate_from_fluid

INLET, OUTLET = "inlet", "outlet"
FLUID = int(ParticleKind.FLUID)
BUFFER = int(ParticleKind.BUFFER)


@dataclass(eq=False)
class OpenBoundary:
    """One buffer zone (static data).

    role          "inlet" or "outlet"
    axis          0 (x) or 1 (y): the plane's normal
    direction     +1 or -1: the flow direction along `axis`
    lower_m       (3,) m, the buffer box's lower corner (z: the floor under it)
    upper_m       (3,) m, its upper corner
    velocity      Law, m/s along the flow direction (inlet); outlets extrapolate it
    depth         Law, m above lower_m z, or not given (the level is the fluid's)
    riemann_base  (U0 [m/s], h0 [m]) or None: an outlet whose velocity follows
                  the level at its plane by the shallow-water characteristic
                  that enters it, u - 2 sqrt(g h) = U0 - 2 sqrt(g h0), so that
                  a long wave leaves without reflection (none: extrapolated)
    """

    role: str
    axis: int
    direction: int
    lower_m: np.ndarray
    upper_m: np.ndarray
    velocity: Law
    depth: Law
    name: str = ""
    riemann_base: tuple | None = None

    @property
    def plane_m(self) -> float:
        """The open plane's coordinate along `axis`: the buffer's downstream
        face for an inlet, its upstream face for an outlet."""
        downstream = self.upper_m[self.axis] if self.direction > 0 else self.lower_m[self.axis]
        upstream = self.lower_m[self.axis] if self.direction > 0 else self.upper_m[self.axis]
        return float(downstream if self.role == INLET else upstream)

    @property
    def thickness_m(self) -> float:
        return float(self.upper_m[self.axis] - self.lower_m[self.axis])

    @property
    def bottom_m(self) -> float:
        return float(self.lower_m[2])

    def level_m(self, position: np.ndarray, time_s: float, support_m: float, dp: float,
                kind: np.ndarray | None = None) -> float:
        """The water level z [m] at the zone: its floor plus the prescribed
        depth, or the highest fluid particle of `position` ((N, 3) m; those
        whose `kind` is FLUID, all where it is not given) within a kernel
        support of the plane, plus dp/2 (the surface its top row stands
        for); the floor where no fluid is near."""
        depth = self.depth.of(time_s)
        if depth is not None:
            return self.bottom_m + depth
        if kind is None:
            kind = np.full(len(position), FLUID, dtype=np.int8)
        highest = highest_fluid_near_plane(position, kind, self.axis, self.plane_m, support_m, *self.extent())
        return highest + 0.5 * dp if np.isfinite(highest) else self.bottom_m

    def extent(self) -> tuple:
        """(lower (3,), upper (3,), other axis or -1): the zone's box across
        the flow, z and the other horizontal axis (-1: 2D, the x-z plane, z
        only), as the particle passes test it."""
        other = 1 - self.axis
        flat = other == 1 and self.upper_m[1] == self.lower_m[1]
        return self.lower_m, self.upper_m, -1 if flat else other


@dataclass
class OpenBoundaryLedger:
    """What crossed the open boundaries (time-varying, kept in checkpoints).

    mass_in_kg        kg (kg/m in 2D), buffer mass that became fluid at inlets
    mass_out_kg       kg, fluid mass that became buffer at outlets (net of what flowed back)
    particles_in      count of buffer particles that became fluid
    particles_out     count of fluid particles that became buffer (net)
    left_run          outlet buffer particles that left the run past the back of a zone
    next_identity     the identity the next created particle takes
    phase_m           per inlet, where its buffer columns stand: s_k = -(k + 1/2) dp + phase
    rows              per inlet, the lattice rows (from the floor up) its buffer holds
    """

    mass_in_kg: float = 0.0
    mass_out_kg: float = 0.0
    particles_in: int = 0
    particles_out: int = 0
    left_run: int = 0
    next_identity: int = 0
    phase_m: list = field(default_factory=list)
    rows: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class OpenBoundaries:
    """Advances the buffers of a case's open boundaries and imposes their
    values; owns the ledger."""

    def __init__(self, boundaries: list[OpenBoundary], parameters, state: ParticleState):
        self.boundaries = list(boundaries)
        self.parameters = parameters
        self.dp = parameters.particle_spacing_m
        self.layers = [int(round(b.thickness_m / self.dp)) for b in self.boundaries]
        #: each boundary's buffer rows (buffer_members), found for the rows numbered as _members_mark
        #: says and kept until they are renumbered or a particle converts (_forget_members)
        self._member_start = self._member_rows = None
        self._members_mark = None
        self.ledger = OpenBoundaryLedger(next_identity=int(state.identity.max()) + 1 if state.count else 0,
                                         phase_m=[0.0] * len(self.boundaries),
                                         rows=[self._rows_held(state, i) for i in range(len(self.boundaries))])
        self._ghost = np.zeros((0, 3))
        self._ghost_rows = np.zeros(0, dtype=np.int64)     # the rows _ghost holds offsets for,
        self._ghost_mark = None                             # numbered as state.rows_mark() says

    def _rows_held(self, state: ParticleState, index: int) -> int:
        mine = self._members(state, index)
        if not len(mine):
            return 0
        return int(np.floor((state.position[mine, 2].max() - self.boundaries[index].bottom_m) / self.dp)) + 1

    def _members(self, state: ParticleState, index: int) -> np.ndarray:
        """The rows of boundary `index`'s buffer particles."""
        if not state.same_rows(self._members_mark):
            self._member_start, self._member_rows = buffer_members(state.kind, state.group, len(self.boundaries))
            self._members_mark = state.rows_mark()
        return self._member_rows[self._member_start[index]:self._member_start[index + 1]]

    def _forget_members(self) -> None:
        self._members_mark = None                  # kinds or groups changed

    # -- the level and the imposed values ------------------------------------
    def level_m(self, state: ParticleState, index: int, time_s: float) -> float:
        """The water level z [m] at boundary `index` (OpenBoundary.level_m)."""
        return self.boundaries[index].level_m(state.position, time_s, self.parameters.support_radius_m, self.dp,
                                              state.kind)

    def riemann_velocity(self, boundary: OpenBoundary, level_m: float) -> float:
        """The outflow velocity [m/s] of a non-reflecting outlet at the level
        level_m: U0 + 2 (sqrt(g h) - sqrt(g h0)), h the depth at its plane."""
        gravity = -self.parameters.gravity_m_s2[2]
        base_velocity, base_depth = boundary.riemann_base
        depth = max(level_m - boundary.bottom_m, 0.0)
        return base_velocity + 2.0 * (np.sqrt(gravity * depth) - np.sqrt(gravity * base_depth))

    def impose(self, state: ParticleState, cells, constants, dim: int, time_s: float) -> None:
        """The buffers' density and velocity for a rate evaluation at time_s
        (cells: the state's grid, constants: the fluid rates')."""
        outlets = []
        for index, boundary in enumerate(self.boundaries):
            mine = self._members(state, index)
            if not len(mine):
                continue
            if boundary.role == INLET:
                self._impose_hydrostatic(state, mine, self.level_m(state, index, time_s), boundary,
                                         boundary.direction * boundary.velocity.of(time_s))
            else:
                outlets.append((index, mine))
        if outlets:
            if len(self._ghost) != state.count:
                self._ghost = np.zeros((state.count, 3))
            elif state.same_rows(self._ghost_mark):
                clear_rows(self._ghost, self._ghost_rows)     # only the rows the last call set
            else:
                self._ghost[:] = 0.0                        # renumbered or converted since
            self._ghost_rows = np.concatenate([mine for _, mine in outlets])
            self._ghost_mark = state.rows_mark()
            for index, mine in outlets:
                boundary = self.boundaries[index]
                set_ghost_offsets(mine, state.position, self._ghost, boundary.axis, boundary.direction,
                                  boundary.plane_m, 0.25 * self.dp)
            extrapolate_from_fluid(state, cells, constants, dim, self._ghost)
            for index, mine in outlets:
                boundary = self.boundaries[index]
                # hydrostatic below the level, prescribed or the fluid's at the plane: the mDBC fit of the
                # density is kernel-deficient near the free surface, and the outlet then drew the channel
                # down (6 % in 4 s at h / dp = 10)
                level = self.level_m(state, index, time_s)
                riemann = boundary.riemann_base is not None
                self._impose_hydrostatic(state, mine, level, boundary, boundary.direction
                                         * self.riemann_velocity(boundary, level) if riemann else None)

    def _impose_hydrostatic(self, state, rows, level_m, boundary, signed_velocity):
        """Hydrostatic density below level_m on `rows`, and where
        signed_velocity [m/s] is given, that velocity along the flow axis."""
        p = self.parameters
        impose_hydrostatic(rows, state.position, state.density, state.velocity, level_m, p.reference_density_kg_m3,
                           -p.reference_density_kg_m3 * p.gravity_m_s2[2], p.tait_b_pa, 1.0 / p.eos_gamma,
                           boundary.axis, 0.0 if signed_velocity is None else signed_velocity,
                           signed_velocity is not None)

    # -- moving the buffers and converting particles ---------------------------
    def advance(self, state: ParticleState, time_s: float, dt: float) -> bool:
        """Move the buffers over dt to time_s and convert what crossed; True
        where particles were added or removed (rows renumbered)."""
        added, removed = [], []
        converted = False
        for index, boundary in enumerate(self.boundaries):
            if boundary.role == INLET:
                new, gone, changed = self._advance_inlet(state, index, time_s, dt)
            else:
                new, gone, changed = self._advance_outlet(state, index, dt)
            added += new
            removed += [gone] if len(gone) else []
            converted |= changed
        if removed:
            keep = np.ones(state.count, dtype=bool)
            keep[np.concatenate(removed)] = False
            state.keep(keep)
        if added:
            self._append(state, np.concatenate(added))
        renumbered = bool(added) or bool(removed)
        if converted and not renumbered:
            state.row_revision += 1          # kinds changed: an index of the rows' pairs no longer holds
        return renumbered

    def _advance_inlet(self, state, index, time_s, dt):
        boundary, dp = self.boundaries[index], self.dp
        u = boundary.velocity.of(time_s)
        mine = self._members(state, index)
        crossed = move_inlet(mine, state.position, boundary.axis, boundary.direction, boundary.plane_m, u * dt)
        self.ledger.phase_m[index] = (self.ledger.phase_m[index] + u * dt + 0.5 * dp) % dp - 0.5 * dp
        new = []
        if len(crossed):
            self._become_fluid(state, crossed)
            self._forget_members()
            self.ledger.mass_in_kg += state.mass_of(crossed)
            self.ledger.particles_in += len(crossed)
            behind = state.position[crossed].copy()
            behind[:, boundary.axis] -= boundary.direction * self.layers[index] * dp
            new.append(behind)
        gone = np.zeros(0, dtype=np.int64)
        # the buffer filled to the level: rows added as it rises, taken away as it falls
        level = self.level_m(state, index, time_s)
        rows_max = int(round((boundary.upper_m[2] - boundary.bottom_m) / dp))
        target = min(max(math.ceil((level - boundary.bottom_m) / dp - 0.5), 0), rows_max)
        held = self.ledger.rows[index]
        if target > held:
            new.append(self._rows(index, held, target))
        elif target < held:
            z_cut = boundary.bottom_m + target * dp
            still = self._members(state, index)
            gone = still[state.position[still, 2] > z_cut]
        self.ledger.rows[index] = target
        return new, gone, bool(len(crossed))

    def _rows(self, index: int, first: int, end: int) -> np.ndarray:
        """(M, 3) m, the buffer particles of lattice rows first..end-1 at the inlet's present phase."""
        boundary, dp = self.boundaries[index], self.dp
        columns = -(np.arange(self.layers[index]) + 0.5) * dp + self.ledger.phase_m[index]
        z = boundary.bottom_m + (np.arange(first, end) + 0.5) * dp
        lower, upper, other = boundary.extent()
        if other >= 0:
            across = lower[other] + (np.arange(int(round((upper[other] - lower[other]) / dp))) + 0.5) * dp
        else:
            across = np.array([0.0])
            other = 1                                  # 2D: the columns stand at y = 0
        grid = np.array(np.meshgrid(columns, across, z, indexing="ij")).reshape(3, -1).T
        points = np.zeros((len(grid), 3))
        points[:, boundary.axis] = boundary.plane_m + boundary.direction * grid[:, 0]
        points[:, other] = grid[:, 1]
        points[:, 2] = grid[:, 2]
        return points

    def _advance_outlet(self, state, index, dt):
        boundary = self.boundaries[index]
        mine = self._members(state, index)
        extent = boundary.extent()
        # back: flowed back into the domain; past: past the back, or out of the zone's sides
        back, past = move_outlet(mine, state.position, state.velocity, dt, boundary.axis, boundary.direction,
                                 boundary.plane_m, boundary.thickness_m, *extent)
        fluid_out = fluid_inside_zone(state.position, state.kind, boundary.axis, boundary.direction,
                                      boundary.plane_m, boundary.thickness_m, *extent)
        changed = bool(len(fluid_out) or len(back))
        if len(fluid_out):
            state.kind[fluid_out] = BUFFER
            state.group[fluid_out] = index
            self.ledger.mass_out_kg += state.mass_of(fluid_out)
            self.ledger.particles_out += len(fluid_out)
        if len(back):
            self._become_fluid(state, back)
            self.ledger.mass_out_kg -= state.mass_of(back)
            self.ledger.particles_out -= len(back)
        if changed:
            self._forget_members()
        self.ledger.left_run += len(past)
        return [], past, changed

    @staticmethod
    def _become_fluid(state: ParticleState, rows: np.ndarray) -> None:
        state.kind[rows] = FLUID
        state.group[rows] = NO_GROUP
        state.velocity_previous[rows] = state.velocity[rows]
        state.density_previous[rows] = state.density[rows]

    def _append(self, state: ParticleState, position: np.ndarray) -> None:
        """New buffer particles at `position`, each given to the inlet whose
        box holds it, their values imposed at the next evaluation."""
        group = np.full(len(position), NO_GROUP, dtype=np.int32)
        for index, boundary in enumerate(self.boundaries):
            inside = np.all((position >= boundary.lower_m - 1e-9) & (position <= boundary.upper_m + 1e-9), axis=1)
            group[inside & (group == NO_GROUP)] = index
        if np.any(group == NO_GROUP):
            raise ConfigError("an inlet's new buffer particle fell outside its zone")   # a bug, not an input
        p = self.parameters
        count = len(position)
        rows = {"position": position, "velocity": np.zeros((count, 3)),
                "density": np.full(count, p.reference_density_kg_m3), "mass": np.full(count, p.particle_mass_kg),
                "kind": np.full(count, BUFFER), "group": group, "reference_position": position,
                "velocity_previous": np.zeros((count, 3)), "density_previous": np.full(count, p.reference_density_kg_m3),
                "ghost_offset": np.zeros((count, 3)),
                "identity": np.arange(self.ledger.next_identity, self.ledger.next_identity + count)}
        self.ledger.next_identity += count
        state.append({name: np.asarray(values, dtype=FIELD_DTYPES[name]) for name, values in rows.items()})
