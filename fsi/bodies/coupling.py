"""Fluid-body coupling (seed Eqs. 12-15), as two calls in the Chrono::FSI
manner: fluid forces to the solids, solid states to the fluid.

Fluid forces to the solids. The rate pass gives each body particle k the force
per unit mass f_k that its fluid neighbours exert on it (Eq. 12), computed
with the same symmetric pair term that acts on the fluid (Eq. 13: action =
reaction, so the fluid feels the body). The body's fluid wrench is
    F = sum_k m_k f_k,   T = sum_k (r_k - R0) x m_k f_k          (Eq. 14)
in the world frame, at and about the centre of mass R0. Gravity on the body's
own mass is the backend's business. The DBC contact of body particles with
walls and other bodies (fsi.sph.rates) is summed the same way into a contact
wrench; the backend gets the total, the output both.

Solid states to the fluid. After the backend steps, every particle of a body
is put back on the body exactly,
    r_k = R0 + R(q) r_k^body,   u_k = V + Omega x (r_k - R0)     (Eq. 15)
with r_k^body its offset from the centre of mass at t = 0, so positions never
drift. Groups with a prescribed motion follow the same kinematics.

Each step the system makes the two calls, in this order:
    coupling.advance(state, rates, dt)    wrenches summed and applied, the backend
                                          stepped, every body state read once
    coupling.place_boundaries(state, t)   the particles placed from those states
and everything else that needs a body's state in the step (the guards, the
samplers, the output, checkpoints) reads `coupling.states`, never the backend.

A body asleep until wet (RigidBodySpec.asleep_until_wet) costs nothing while
dry: the pair loop treats its particles as dry wall, it gets no wrench, and
the backend holds it (set_held: no integration, no contact tests against the
static geometry). It wakes, for good, once a fluid particle is in a cell next
to one of its particles or an awake body's particles come within a kernel
support of its bounding box. A body held until a time (RigidBodySpec.held_until_s)
sleeps the same way until then.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from fsi.bodies.flooding import flooding_wrench, next_inside_level
from fsi.bodies.restraint import carried_mass_scale, rig_force
from fsi.bodies.types import BodyState, RigidBodyAdapter, Wrench, require_protocol
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.bodies.rotation import to_matrix


def place_rigid_group(state: ParticleState, members: np.ndarray, reference_at_start: np.ndarray,
                      body: BodyState, turn: np.ndarray | None = None, planar: bool = False) -> None:
    """Eq. 15 for the particles `members` of one rigid group. `turn`, the
    rotation since the last placement, carries the ghost offsets (mDBC) along.
    planar (2D runs): y is set exactly to 0. Round-off from a backend (1e-17 m/s
    out of the plane) would otherwise grow: a compressed 2D particle layer has
    nothing holding it in y."""
    carry_ghosts = turn is not None and len(state.ghost_offset) > 0
    _place_group(state.position, state.velocity, state.reference_position, state.ghost_offset, members,
                 np.asarray(reference_at_start, dtype=np.float64), to_matrix(body.orientation_wxyz),
                 body.position_m, body.linear_velocity_m_s, body.angular_velocity_rad_s,
                 turn if carry_ghosts else _NO_TURN, carry_ghosts, planar)


_NO_TURN = np.eye(3)


@njit(cache=True)
def _place_group(position, velocity, reference_position, ghost_offset, members, reference_at_start, rotation,
                 centre, linear, angular, turn, carry_ghosts, planar):
    """r_k = R0 + R(q) (r_k(0) - R0(0)), u_k = V + Omega x (r_k - R0), each member."""
    for i in range(members.shape[0]):
        k = members[i]
        bx = reference_position[k, 0] - reference_at_start[0]
        by = reference_position[k, 1] - reference_at_start[1]
        bz = reference_position[k, 2] - reference_at_start[2]
        ax = rotation[0, 0] * bx + rotation[0, 1] * by + rotation[0, 2] * bz
        ay = rotation[1, 0] * bx + rotation[1, 1] * by + rotation[1, 2] * bz
        az = rotation[2, 0] * bx + rotation[2, 1] * by + rotation[2, 2] * bz
        position[k, 0] = centre[0] + ax
        position[k, 1] = 0.0 if planar else centre[1] + ay
        position[k, 2] = centre[2] + az
        velocity[k, 0] = linear[0] + angular[1] * az - angular[2] * ay
        velocity[k, 1] = 0.0 if planar else linear[1] + angular[2] * ax - angular[0] * az
        velocity[k, 2] = linear[2] + angular[0] * ay - angular[1] * ax
        if carry_ghosts:
            gx = ghost_offset[k, 0]
            gy = ghost_offset[k, 1]
            gz = ghost_offset[k, 2]
            for d in range(3):
                ghost_offset[k, d] = turn[d, 0] * gx + turn[d, 1] * gy + turn[d, 2] * gz


def fluid_wrenches(state: ParticleState, acceleration: np.ndarray, centres_of_mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 14 for every body at once, from per-unit-mass particle forces: (forces (B, 3) N, torques (B, 3) N m),
    world frame, about each body's centre of mass; per metre of depth in 2D. Mass times acceleration
    in double (both are stored in single, and many particles are summed)."""
    forces = np.zeros((len(centres_of_mass), 3))
    torques = np.zeros((len(centres_of_mass), 3))
    _sum_wrenches(state.kind, state.group, state.mass, state.position, acceleration,
                  np.ascontiguousarray(centres_of_mass, dtype=np.float64), forces, torques)
    return forces, torques


@njit(cache=True)
def _sum_wrenches(kind, group, mass, position, acceleration, centres, forces, torques):
    """One pass over the particles (a mask per body would be B passes)."""
    for a in range(kind.shape[0]):
        if kind[a] != BODY:
            continue
        body = group[a]
        m = float(mass[a])
        fx = m * acceleration[a, 0]
        fy = m * acceleration[a, 1]
        fz = m * acceleration[a, 2]
        rx = position[a, 0] - centres[body, 0]
        ry = position[a, 1] - centres[body, 1]
        rz = position[a, 2] - centres[body, 2]
        forces[body, 0] += fx
        forces[body, 1] += fy
        forces[body, 2] += fz
        torques[body, 0] += ry * fz - rz * fy
        torques[body, 1] += rz * fx - rx * fz
        torques[body, 2] += rx * fy - ry * fx


BODY = int(ParticleKind.BODY_BOUNDARY)


@njit(cache=True)
def _bodies_near_fluid(kind, group, position, cell_of, wet, awake, near, lower, upper):
    """near[g] = True for each asleep body g with a particle in a cell next to
    fluid; lower and upper (B, 3): each body's particles' bounding box (left
    as +inf / -inf for a body without particles)."""
    for a in range(kind.shape[0]):
        if kind[a] != BODY:
            continue
        g = group[a]
        for d in range(3):
            lower[g, d] = min(lower[g, d], position[a, d])
            upper[g, d] = max(upper[g, d], position[a, d])
        if not (awake[g] or near[g]) and wet[cell_of[a]]:
            near[g] = True


class BodyCoupling:
    """Owns the link between the particles of a case and a rigid-body backend.

    Particle groups: BODY_BOUNDARY particles of group i belong to free body i
    (registered with the backend in case order); MOVING_BOUNDARY particles of
    group g follow the prescribed motion case.motions[g]."""

    def __init__(self, case, adapter: RigidBodyAdapter | None):
        self.specs = list(case.bodies)
        self.motions = dict(case.motions)
        self.planar = case.parameters.dim == 2
        self.adapter = adapter
        if self.specs and adapter is None:
            raise ValueError("a case with free bodies needs a rigid-body adapter")
        if adapter is not None:
            require_protocol(adapter)
        for spec in self.specs:
            adapter.add_body(spec)
        for name, geometry in case.statics:
            if adapter is not None:
                adapter.add_static(name, geometry)
        self._centre_at_start = np.array([s.mass.centre_of_mass_m for s in self.specs]).reshape(-1, 3)
        self._orientation = {("body", i): s.initial_state.orientation_wxyz for i, s in enumerate(self.specs)}
        #: (B, 3) the last fluid force [N] and torque [N m] on each body, and the
        #: DBC contact part from walls and other bodies; world frame, per metre in 2D
        self.last_forces = np.zeros((len(self.specs), 3))
        self.last_torques = np.zeros((len(self.specs), 3))
        self.last_contact_forces = np.zeros((len(self.specs), 3))
        self.last_contact_torques = np.zeros((len(self.specs), 3))
        #: (B, 3) N, world: the weight of the water inside each flooding body (fsi.bodies.flooding)
        self.last_flooding_forces = np.zeros((len(self.specs), 3))
        #: (B, 3) N, world: each body's rig force (fsi.bodies.restraint: springs and dampers), 0 without a rig
        self.last_rig_forces = np.zeros((len(self.specs), 3))
        #: the indices of the bodies on a rig (their springs hold the centre of mass's start position)
        self.rigged = [i for i, s in enumerate(self.specs) if s.rig is not None]
        #: (B,) m, the water level inside each flooding body above its ground plane (0 for the others)
        self.inside_level_m = np.zeros(len(self.specs))
        #: (B,) bool: the bodies whose particles meet walls and other bodies (RigidBodySpec.contact_by_particles)
        self.particle_contact = np.array([s.contact_by_particles for s in self.specs], dtype=bool)
        #: the indices of the bodies that flood
        self.flooding = [i for i, s in enumerate(self.specs) if s.flooding is not None]
        self._water_density = case.parameters.reference_density_kg_m3
        self._gravity = np.asarray(case.parameters.gravity_m_s2, dtype=float)
        self._indexed: tuple | None = None    # the rows_mark of the state the index below was built from
        self._members: dict[tuple[int, int], np.ndarray] = {}
        #: (B,) bool: the bodies that sleep until fluid reaches them; (B,) s: the time each is held to
        self._waits_for_water = np.array([s.asleep_until_wet for s in self.specs], dtype=bool)
        self._held_until_s = np.array([s.held_until_s for s in self.specs], dtype=float)
        #: (B,) bool: whether each body takes part (False while asleep until wet or held)
        self.awake = ~self._waits_for_water & (self._held_until_s <= 0)
        #: (B,) s, simulated time each body woke (0 for bodies awake from the start, NaN while asleep)
        self.woken_at_s = np.where(self.awake, 0.0, math.nan)
        self._hold_asleep()
        #: every body's state [BodyState, world frame] at the end of the last
        #: step, read from the backend once a step (advance) and at the start
        self.states: list[BodyState] = self._read_states()

    def _hold_asleep(self) -> None:
        """Tell the backend which bodies sleep (it neither integrates nor tests them)."""
        for i in range(self.body_count):
            self.adapter.set_held(i, not self.awake[i])

    def _read_states(self) -> list[BodyState]:
        return [self.adapter.state(i) for i in range(self.body_count)]

    def _group_members(self, state: ParticleState) -> dict[tuple[int, int], np.ndarray]:
        """(kind, group) -> particle indices; rebuilt only when the particles
        have been reordered or removed, or the state replaced."""
        if not state.same_rows(self._indexed):
            self._members = {}
            for kind in (ParticleKind.MOVING_BOUNDARY, ParticleKind.BODY_BOUNDARY):
                rigid = np.flatnonzero(state.kind == kind)
                groups = state.group[rigid]
                for group in np.unique(groups):
                    self._members[(int(kind), int(group))] = rigid[groups == group]
            self._indexed = state.rows_mark()
        return self._members

    @property
    def body_count(self) -> int:
        return len(self.specs)

    # -- checkpoints --------------------------------------------------------------
    def save_state(self) -> dict[str, np.ndarray]:
        """The last wrenches and the poses the rigid groups were last placed at."""
        keys = sorted(self._orientation)
        return {"last_forces": self.last_forces, "last_torques": self.last_torques,
                "last_contact_forces": self.last_contact_forces, "last_contact_torques": self.last_contact_torques,
                "last_flooding_forces": self.last_flooding_forces, "inside_level_m": self.inside_level_m,
                "last_rig_forces": self.last_rig_forces,
                "awake": self.awake, "woken_at_s": self.woken_at_s,
                "placed_keys": np.array([f"{kind}:{index}" for kind, index in keys], dtype="S"),
                "placed_orientation_wxyz": np.array([self._orientation[k] for k in keys]).reshape(-1, 4)}

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        for name in ("last_forces", "last_torques", "last_contact_forces", "last_contact_torques"):
            setattr(self, name, np.array(arrays[name]))
        for name in ("last_flooding_forces", "inside_level_m", "last_rig_forces"):
            if name in arrays:                     # checkpoints from before flooding bodies and rigs have none
                setattr(self, name, np.array(arrays[name]))
        if "awake" in arrays:
            self.awake = np.array(arrays["awake"], dtype=bool)
            self.woken_at_s = np.array(arrays["woken_at_s"], dtype=float)
            self._hold_asleep()
        for key, orientation in zip(arrays["placed_keys"], arrays["placed_orientation_wxyz"]):
            kind, index = key.decode().split(":")
            self._orientation[(kind, int(index))] = np.array(orientation)
        self._indexed = None
        if self.adapter is not None:
            self.states = self._read_states()      # the backend's, as the checkpoint put them back

    # -- fluid forces to the solids, and the solids' step ------------------------
    def advance(self, state: ParticleState, rates, dt: float, outside_levels_m: dict | None = None) -> None:
        """The bodies' step, once: Eq. 14 wrenches (fluid + DBC contact, from
        fsi.sph.rates.Rates, about the centres of the states at the step's
        start) and the weight of the water inside flooding bodies (their
        outside level [m above the ground plane] by body index in
        outside_levels_m) and each rig's springs and dampers (fsi.bodies.restraint,
        its carried mass by scaling those axes' force) applied to the awake
        bodies, the backend stepped over dt, and every body's state read back
        into `states`."""
        if not self.body_count:
            return
        if self.awake.any():
            centres = np.array([s.position_m for s in self.states])
            self.last_forces, self.last_torques = fluid_wrenches(state, rates.acceleration, centres)
            self.last_contact_forces, self.last_contact_torques = fluid_wrenches(state, rates.contact_acceleration,
                                                                                 centres)
        flooding_torques = np.zeros((self.body_count, 3))
        for i in self.flooding:
            if not self.awake[i]:
                continue
            interior = self.specs[i].flooding
            outside = (outside_levels_m or {}).get(i, self.inside_level_m[i])
            self.inside_level_m[i] = next_inside_level(interior, self.inside_level_m[i], outside, dt)
            self.last_flooding_forces[i], flooding_torques[i] = flooding_wrench(
                interior, self.inside_level_m[i], to_matrix(self.states[i].orientation_wxyz), self._water_density,
                self._gravity)
        for i in self.rigged:
            if self.awake[i]:
                self.last_rig_forces[i] = rig_force(self.specs[i].rig, self.states[i].position_m,
                                                    self.states[i].linear_velocity_m_s, self._centre_at_start[i])
        for i in np.flatnonzero(self.awake):
            force = (self.last_forces[i] + self.last_contact_forces[i] + self.last_flooding_forces[i]
                     + self.last_rig_forces[i])
            if self.specs[i].rig is not None:
                force = force * carried_mass_scale(self.specs[i].rig, self.specs[i].mass.mass_kg)
            self.adapter.apply_wrench(int(i), Wrench(
                force, self.last_torques[i] + self.last_contact_torques[i] + flooding_torques[i]))
        self.adapter.step(dt)
        self.states = self._read_states()

    def wake_bodies(self, state: ParticleState, cells, support_m: float, time_s: float) -> list[int]:
        """Wake the asleep bodies whose hold (RigidBodySpec.held_until_s) is over
        and, for those asleep until wet, that fluid or an awake body has
        reached; returns their indices."""
        due = ~self.awake & (time_s >= self._held_until_s)
        if not due.any():
            return []
        near = np.zeros(self.body_count, dtype=bool)
        lower = np.full((self.body_count, 3), np.inf)
        upper = np.full((self.body_count, 3), -np.inf)
        _bodies_near_fluid(state.kind, state.group, state.position, cells.cell_of, cells.wet, self.awake, near,
                           lower, upper)
        # or an awake body within the support (bounding boxes)
        for i in np.flatnonzero(~self.awake & ~near):
            for j in np.flatnonzero(self.awake):
                if np.all(lower[j] <= upper[i] + support_m) and np.all(lower[i] <= upper[j] + support_m):
                    near[i] = True
                    break
        woken = np.flatnonzero(due & (near | ~self._waits_for_water))
        self.awake[woken] = True
        self.woken_at_s[woken] = time_s
        if len(woken):
            self._hold_asleep()
        return woken.tolist()

    # -- solid states to the fluid ---------------------------------------------
    def place_boundaries(self, state: ParticleState, time_s: float) -> None:
        """Eq. 15: body particles at the poses of `states`, prescribed groups
        at their pose for time t."""
        members = self._group_members(state)
        none = np.zeros(0, dtype=np.int64)
        for group, motion in self.motions.items():
            self._place(state, members.get((int(ParticleKind.MOVING_BOUNDARY), group), none), ("motion", group),
                        np.asarray(motion.reference_point_m, dtype=float), motion.state(time_s))
        for i, body in enumerate(self.states):
            if not self.awake[i]:
                continue         # held where it was placed
            self._place(state, members.get((int(ParticleKind.BODY_BOUNDARY), i), none), ("body", i),
                        self._centre_at_start[i], body)

    def _place(self, state, members, key, reference_at_start, body: BodyState) -> None:
        previous = self._orientation.get(key)
        turn = None
        if previous is not None and not np.array_equal(previous, body.orientation_wxyz):
            turn = to_matrix(body.orientation_wxyz) @ to_matrix(previous).T
        self._orientation[key] = body.orientation_wxyz
        place_rigid_group(state, members, reference_at_start, body, turn, self.planar)
