"""The built-in rigid-body backend: a second-order, symplectic quaternion
integrator, with contact found on the meshes by python-fcl.

Translation: velocity Verlet split across steps. Each step kicks the velocity
by half a step with the new wrench (finishing the previous step), kicks it
again by half a step and drifts the position:
    v^n     = v^{n-1/2} + dt_{n-1}/2 a^n
    v^{n+1/2} = v^n + dt_n/2 a^n
    x^{n+1} = x^n + dt_n v^{n+1/2}
which is the leapfrog of the fluid's Verlet scheme, second order for any
step sequence.

Rotation: the world angular momentum L gets the same half kicks with the
torque. In between, the free rotation with L fixed is integrated by splitting
the kinetic energy L_b . I_b^{-1} L_b / 2 into its three body-axis parts, each
of which is an exact rotation about one principal axis (Dullweber, Leimkuhler
& McLachlan 1997, J. Chem. Phys. 107): symmetric Strang splitting
x(dt/2) y(dt/2) z(dt) y(dt/2) x(dt/2). It is second order and time-reversible,
keeps |L| exactly and the energy within a bounded error, keeps q unit (it
only multiplies unit quaternions), and reproduces Euler's equations with the
gyroscopic term, since the world inertia R I_b R^T turns with the body.

Locked degrees of freedom: locked translation components have zero velocity.
A body free to turn about one world axis k (2D runs: y) keeps
L_k = I_kk omega_k, with I_kk constant under rotation about k, and turns by
the exact exponential of omega_k dt; a body with all rotation locked never turns.

Contact (bodies against static geometry and each other): after each kick the
contacts at the current poses (fsi.adapters.fcl_contact) act as impulses.
Normal: a spring-dashpot penalty F = k d - c v_n (never pulling), with the
pair's stiffness k = m* (2 pi / contact_time_s)^2 (m* the reduced mass)
shared among four contact points (a face on a face), and the damping ratio that gives the pair's
restitution e for this spring-dashpot, found per e and sub-step by
integrating the one-dimensional impact with the solver's own discrete scheme
(the contact ends when the force, not the overlap, falls to zero, so the
textbook zeta = -ln e / sqrt(pi^2 + ln^2 e) would bounce back harder than
asked: e = 0.12 at zeta = 1; and a ratio found for vanishing sub-steps gave
e = 0.55 instead of 0.5 at h omega = 0.3).
Friction: Coulomb in impulse form: each contact's accumulated tangential
impulse removes the sliding velocity at its point, clamped to mu x its
normal impulse, so a block sticks when it can and slides with mu N otherwise.
Normal and friction impulses are solved together by projected Gauss-Seidel
passes, warm-started from the last sub-step's forces. A step is cut into sub-steps no longer than
contact_time_s / 20 (the spring is resolved) and short enough that no body
moves more than a tenth of its size in one (it cannot tunnel).
Pairs combine as Bullet does: a body against static geometry uses its own
friction and restitution, two bodies the products of theirs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from numba import njit

from fsi.bodies.types import BodyState, RigidBodySpec, Wrench
from fsi.config import ConfigError
from fsi.bodies.rotation import (conjugate, from_matrix, from_rotation_vector, multiply, multiply_compiled,
                                 normalised, to_matrix)

from fsi.adapters.contact_solve import solve_contacts, warm_start
from fsi.adapters.fcl_contact import Contact, MeshContacts


@dataclass
class _Body:
    spec: RigidBodySpec
    principal_moments: np.ndarray       # (3,) kg m^2
    principal_axes: np.ndarray          # (3, 3) columns: body-frame principal axes
    position: np.ndarray                # (3,) centre of mass, world
    orientation: np.ndarray             # (4,) wxyz, body -> world
    velocity: np.ndarray                # (3,) at the half step after the last drift
    angular_momentum: np.ndarray        # (3,) world, at the same half step
    wrench: Wrench
    last_dt: float = 0.0                # 0 until the first step: nothing to finish
    # inverse_inertia() of the orientation array it was computed for
    _inverse_for: np.ndarray | None = field(default=None, repr=False, compare=False)
    _inverse: np.ndarray | None = field(default=None, repr=False, compare=False)

    @cached_property
    def principal_orientation(self) -> np.ndarray:
        """The quaternion (wxyz) of the principal frame in the body frame."""
        return from_matrix(self.principal_axes)

    @cached_property
    def translation_free(self) -> np.ndarray:
        return np.array(self.spec.dofs.translation, dtype=float)

    @cached_property
    def rotation_free(self) -> np.ndarray:
        return np.array(self.spec.dofs.rotation, dtype=float)

    def world_inertia(self) -> np.ndarray:
        rotation = to_matrix(self.orientation)
        return rotation @ self.spec.mass.inertia_kg_m2 @ rotation.T

    def inverse_inertia(self) -> np.ndarray:
        """World-frame inverse inertia restricted to the free rotations
        (read-only: it is kept for as long as the orientation array is the
        same one; every turn of the body assigns a new array)."""
        if self._inverse_for is self.orientation:
            return self._inverse
        free = self.rotation_free
        if free.sum() == 0:
            inverse = np.zeros((3, 3))
        elif free.sum() == 1:
            axis = int(np.argmax(free))
            inverse = np.zeros((3, 3))
            inverse[axis, axis] = 1.0 / self.world_inertia()[axis, axis]
        else:
            inverse = np.linalg.inv(self.world_inertia())
        inverse.setflags(write=False)
        self._inverse_for, self._inverse = self.orientation, inverse
        return inverse

    def angular_velocity(self, angular_momentum: np.ndarray) -> np.ndarray:
        return self.inverse_inertia() @ angular_momentum


class BuiltinAdapter:
    """Quaternion rigid-body integrator; see the module docstring."""

    name = "builtin"
    #: projected Gauss-Seidel passes over the contacts of a sub-step (normal and
    #: friction), at most; they stop once no impulse changed by more than
    #: contact_tolerance x the largest normal impulse. Eight fixed passes left a
    #: stack of three boxes creeping (0.05 degrees/s of tilt); converged, it stands.
    contact_iterations = 64
    contact_tolerance = 1e-4
    #: the pair stiffness m* (2 pi / contact_time_s)^2 is split over this many
    #: points (a face resting on a face has four)
    contact_points_per_pair = 4

    def __init__(self, gravity_m_s2=(0.0, 0.0, -9.81), contact_time_s: float = 0.01):
        if not contact_time_s > 0:
            raise ConfigError(f"contact_time_s must be positive, got {contact_time_s!r}")
        self.gravity = np.asarray(gravity_m_s2, dtype=float)
        self.contact_time_s = contact_time_s
        self._bodies: list[_Body] = []
        self._statics: list[tuple[str, object]] = []
        self._contacts = MeshContacts()
        #: bodies neither integrated nor tested for contact (fsi.bodies.coupling: asleep until wet)
        self._held: set[int] = set()
        #: body or structure name -> what its contact shape is ("convex hull",
        #: "N convex parts (its connected components)", or the hull of a concave mesh)
        self.collision_shapes: dict[str, str] = {}
        #: the last sub-step's contact forces, the first guess of the next solve
        #: (warm start): pair (first, second or -1) (K, 2), point (K, 3) m,
        #: normal force (K,) N, tangential force (K, 3) N, world
        self._warm = _no_warm_start()
        self.last_contacts: list[Contact] = []
        #: (B, 3) contact force [N] and torque about the centre of mass [N m] on
        #: each body, the mean over the last step, world frame
        self.contact_forces = np.zeros((0, 3))
        self.contact_torques = np.zeros((0, 3))

    # -- the adapter protocol ------------------------------------------------
    @property
    def body_count(self) -> int:
        return len(self._bodies)

    def add_body(self, spec: RigidBodySpec) -> int:
        moments, axes = np.linalg.eigh(spec.mass.inertia_kg_m2)
        if np.linalg.det(axes) < 0:
            axes[:, 2] *= -1.0          # a proper rotation, so body-axis flows compose
        body = _Body(spec=spec, principal_moments=moments, principal_axes=axes,
                     position=spec.initial_state.position_m.copy(),
                     orientation=spec.initial_state.orientation_wxyz.copy(),
                     velocity=np.zeros(3), angular_momentum=np.zeros(3), wrench=Wrench.zero())
        self._bodies.append(body)
        if spec.geometry is None:          # a body without a mesh takes no part in contact
            self._contacts.add_body(None)
        else:
            parts, self.collision_shapes[spec.name] = _contact_parts(spec.geometry)
            self._contacts.add_body([(np.asarray(part.vertices) - spec.mass.centre_of_mass_m, np.asarray(part.faces))
                                     for part in parts])
        self.contact_forces = np.zeros((len(self._bodies), 3))
        self.contact_torques = np.zeros((len(self._bodies), 3))
        self.set_state(len(self._bodies) - 1, spec.initial_state)
        return len(self._bodies) - 1

    def set_held(self, body: int, held: bool) -> None:
        """A held body stays where set_state put it, with no integration and
        no contact tests, until released (an optional adapter capability)."""
        self._body(body)
        if held:
            self._held.add(body)
        else:
            self._held.discard(body)

    def add_static(self, name: str, geometry) -> None:
        self._statics.append((name, geometry))
        parts, self.collision_shapes[name] = _contact_parts(geometry)
        self._contacts.add_static([(np.asarray(part.vertices), np.asarray(part.faces)) for part in parts])

    def apply_wrench(self, body: int, wrench: Wrench) -> None:
        self._body(body).wrench = wrench

    def step(self, dt: float) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"rigid-body step must be positive, got dt = {dt!r}")
        substeps = self._substeps(dt)
        h = dt / substeps
        impulse = np.zeros((len(self._bodies), 3))
        angular_impulse = np.zeros((len(self._bodies), 3))
        moving = [body for index, body in enumerate(self._bodies) if index not in self._held]
        for _ in range(substeps):
            for body in moving:
                self._kick_for_step(body, h)
            if self._contacts.possible:
                linear, angular = self._resolve_contacts(h)
                impulse += linear
                angular_impulse += angular
            for body in moving:
                self._drift(body, h)
        self.contact_forces = impulse / dt
        self.contact_torques = angular_impulse / dt

    def state(self, body: int) -> BodyState:
        """The best estimate at the integer time: the half-step values pushed
        on by half a step with the wrench of the step just taken, contact
        included (read by the coupling once a step, after the step)."""
        b = self._body(body)
        velocity, angular_momentum = self._kick(b, 0.5 * b.last_dt)
        velocity = velocity + 0.5 * b.last_dt * b.translation_free * self.contact_forces[body] / b.spec.mass.mass_kg
        angular_momentum = angular_momentum + 0.5 * b.last_dt * b.rotation_free * self.contact_torques[body]
        return BodyState(position_m=b.position, orientation_wxyz=b.orientation, linear_velocity_m_s=velocity,
                         angular_velocity_rad_s=b.angular_velocity(angular_momentum))

    def set_state(self, body: int, state: BodyState) -> None:
        b = self._body(body)
        b.position = state.position_m.copy()
        b.orientation = state.orientation_wxyz.copy()
        b.velocity = state.linear_velocity_m_s * b.translation_free
        omega = state.angular_velocity_rad_s * b.rotation_free
        if b.rotation_free.sum() == 1:
            # only the free component is a momentum; the others are constraint reactions
            b.angular_momentum = np.diag(b.world_inertia()) * omega
        else:
            b.angular_momentum = b.world_inertia() @ omega
        b.last_dt = 0.0

    # -- checkpoints (fsi.run.checkpoint): the exact internal state -----------------
    def save_state(self) -> dict[str, np.ndarray]:
        """Half-step velocities and momenta, the last step, the held wrench and
        the last contact forces of every body: a restart continues bit for bit."""
        bodies = self._bodies
        return {"position": np.array([b.position for b in bodies]).reshape(-1, 3),
                "orientation": np.array([b.orientation for b in bodies]).reshape(-1, 4),
                "velocity": np.array([b.velocity for b in bodies]).reshape(-1, 3),
                "angular_momentum": np.array([b.angular_momentum for b in bodies]).reshape(-1, 3),
                "last_dt": np.array([b.last_dt for b in bodies]),
                "wrench_force": np.array([b.wrench.force_n for b in bodies]).reshape(-1, 3),
                "wrench_torque": np.array([b.wrench.torque_n_m for b in bodies]).reshape(-1, 3),
                "contact_forces": self.contact_forces, "contact_torques": self.contact_torques,
                **{f"warm_{key}": value for key, value in self._warm.items()}}

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        if len(arrays["position"]) != len(self._bodies):
            raise ConfigError(f"the checkpoint holds {len(arrays['position'])} bodies, this case "
                              f"{len(self._bodies)}")
        for i, b in enumerate(self._bodies):
            b.position = np.array(arrays["position"][i])
            b.orientation = np.array(arrays["orientation"][i])
            b.velocity = np.array(arrays["velocity"][i])
            b.angular_momentum = np.array(arrays["angular_momentum"][i])
            b.last_dt = float(arrays["last_dt"][i])
            b.wrench = Wrench(arrays["wrench_force"][i], arrays["wrench_torque"][i])
        self.contact_forces = np.array(arrays["contact_forces"])
        self.contact_torques = np.array(arrays["contact_torques"])
        self._warm = ({key: np.array(arrays[f"warm_{key}"]) for key in _no_warm_start()}
                      if "warm_pairs" in arrays else _no_warm_start())

    # -- integration -----------------------------------------------------------
    def _body(self, index: int) -> _Body:
        if not 0 <= index < len(self._bodies):
            raise ConfigError(f"no body with index {index}; {len(self._bodies)} registered")
        return self._bodies[index]

    def _kick(self, body: _Body, duration: float) -> tuple[np.ndarray, np.ndarray]:
        acceleration = body.wrench.force_n / body.spec.mass.mass_kg + self.gravity
        velocity = body.velocity + duration * acceleration * body.translation_free
        angular_momentum = body.angular_momentum + duration * body.wrench.torque_n_m * body.rotation_free
        return velocity, angular_momentum

    def _substeps(self, dt: float) -> int:
        if not self._contacts.possible:
            return 1
        count = int(np.ceil(dt / (self.contact_time_s / 20) - 1e-9))
        for index, body in enumerate(self._bodies):
            size = self._contacts.size(index)
            speed = float(np.linalg.norm(body.velocity)) + float(np.linalg.norm(
                body.angular_velocity(body.angular_momentum))) * size
            count = max(count, int(np.ceil(speed * dt / (0.1 * size) - 1e-9)))
        return max(count, 1)

    def _kick_for_step(self, body: _Body, dt: float) -> None:
        # finish the previous step and start this one: two half kicks
        body.velocity, body.angular_momentum = self._kick(body, 0.5 * (body.last_dt + dt))

    # -- contact -------------------------------------------------------------
    def _resolve_contacts(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Contact impulses over a sub-step h at the current poses; returns the
        impulse and angular impulse (about the centre of mass) each body
        received, (B, 3) N s and (B, 3) N m s. The solve itself is compiled
        (adapters/contact_solve.py); here the contacts become its arrays."""
        bodies = self._bodies
        contacts = self._contacts.find([b.position for b in bodies], [to_matrix(b.orientation) for b in bodies],
                                       skip=self._held)
        self.last_contacts = contacts
        received = np.zeros((len(bodies), 3))
        received_angular = np.zeros((len(bodies), 3))
        if not contacts:
            self._warm = _no_warm_start()
            return received, received_angular
        count = len(contacts)
        pairs = np.array([c.pair for c in contacts], dtype=np.int64).reshape(count, 2)
        points = np.array([c.point for c in contacts], dtype=float).reshape(count, 3)
        normal = np.array([c.normal for c in contacts], dtype=float).reshape(count, 3)
        depth = np.array([c.depth for c in contacts], dtype=float)
        position = np.array([b.position for b in bodies], dtype=float).reshape(-1, 3)
        first, second = pairs[:, 0], pairs[:, 1]
        static = second < 0
        arm_first = points - position[first]
        arm_second = np.where(static[:, None], 0.0, points - position[second])

        def per_pair(values, static_value):
            """A body property of each contact's first and second body (static geometry's is static_value)."""
            values = np.asarray(values, dtype=float)
            return values[first], np.where(static, static_value, values[np.maximum(second, 0)])
        inverse_mass = np.array([1.0 / b.spec.mass.mass_kg for b in bodies])
        inverse_mass_first, inverse_mass_second = per_pair(inverse_mass, 0.0)
        reduced = 1.0 / (inverse_mass_first + inverse_mass_second)
        # Bullet's rule, so that both backends combine alike: walls count as 1
        restitution = np.prod(per_pair([b.spec.restitution for b in bodies], 1.0), axis=0)
        friction = np.prod(per_pair([b.spec.friction for b in bodies], 1.0), axis=0)
        omega = 2 * np.pi / self.contact_time_s
        zeta = np.array([damping_ratio_for_restitution(e, h * omega) for e in restitution])
        # a fixed share per contact point: a share that followed the number of
        # points would change the stiffness whenever a point lifts off, and
        # that pumps energy into a rocking body
        stiffness = reduced * omega ** 2 / self.contact_points_per_pair
        damping = 2.0 * zeta * reduced * omega / self.contact_points_per_pair
        normal_total = np.zeros(count)
        tangent_total = np.zeros((count, 3))
        warm = self._warm
        sizes = np.array([self._contacts.size(c.first) for c in contacts])
        warm_start(pairs, points, sizes, normal, friction, h, warm["pairs"].astype(np.int64).reshape(-1, 2),
                   warm["points"].reshape(-1, 3), warm["normal_n"], warm["tangent_n"].reshape(-1, 3),
                   normal_total, tangent_total)
        velocity = np.array([b.velocity for b in bodies], dtype=float).reshape(-1, 3)
        angular_momentum = np.array([b.angular_momentum for b in bodies], dtype=float).reshape(-1, 3)
        solve_contacts(first, second, arm_first, arm_second, normal, stiffness * depth * h, damping * h, friction,
                       normal_total, tangent_total, inverse_mass,
                       np.array([b.translation_free for b in bodies], dtype=float).reshape(-1, 3),
                       np.array([b.rotation_free for b in bodies], dtype=float).reshape(-1, 3),
                       np.array([b.inverse_inertia() for b in bodies]).reshape(-1, 3, 3),
                       velocity, angular_momentum, received, received_angular,
                       self.contact_iterations, self.contact_tolerance)
        for index in set(first.tolist()) | set(second[~static].tolist()):
            bodies[index].velocity = velocity[index]
            bodies[index].angular_momentum = angular_momentum[index]
        self._warm = {"pairs": pairs, "points": points, "normal_n": normal_total / h, "tangent_n": tangent_total / h}
        return received, received_angular

    def _drift(self, body: _Body, dt: float) -> None:
        body.position = body.position + dt * body.velocity
        free = body.rotation_free.sum()
        if free == 1:
            omega = body.angular_velocity(body.angular_momentum)
            body.orientation = normalised(multiply(from_rotation_vector(omega * dt), body.orientation))
        elif free == 3:
            body.orientation = self._free_rotation(body, dt)
        body.last_dt = dt

    def _free_rotation(self, body: _Body, dt: float) -> np.ndarray:
        """Torque-free flow over dt with L fixed in the world, by body-axis splitting."""
        q_axes = body.principal_orientation
        q = multiply(body.orientation, q_axes)
        # angular momentum in the principal frame
        pi = to_matrix(q).T @ body.angular_momentum
        q = normalised(_principal_splitting(q, pi, body.principal_moments, dt))
        return normalised(multiply(q, conjugate(q_axes)))


@njit(cache=True)
def _principal_splitting(q, pi, moments, dt):
    """The orientation of the principal frame q (wxyz) after the torque-free
    flow over dt, as x(dt/2) y(dt/2) z(dt) y(dt/2) x(dt/2): each an exact
    turn about one principal axis by dt L_k / I_k, which turns pi, the
    angular momentum in the principal frame, the other way (L is fixed in
    the world). Compiled: five small turns, each a handful of products."""
    pi = pi.copy()
    for stage in range(5):
        axis = (0, 1, 2, 1, 0)[stage]
        angle = (1.0 if stage == 2 else 0.5) * dt * pi[axis] / moments[axis]
        half_cos = math.cos(0.5 * angle)
        half_sin = math.sin(0.5 * angle)
        # q <- q (cos, sin e_axis): a turn about the body axis
        turn = np.zeros(4)
        turn[0] = half_cos
        turn[1 + axis] = half_sin
        q = multiply_compiled(q, turn)
        # pi <- R(turn)^T pi, R's entries from the half angle as the quaternion's matrix has them
        c = 1.0 - 2.0 * half_sin * half_sin
        s = 2.0 * half_sin * half_cos
        first, second = (1, 2) if axis == 0 else ((2, 0) if axis == 1 else (0, 1))
        a, b = pi[first], pi[second]
        pi[first] = c * a + s * b
        pi[second] = -s * a + c * b
    return q


def _impact_restitution(zeta: float, step: float) -> float:
    """Rebound / approach speed of a unit mass hitting a spring-dashpot
    (omega = 1, damping ratio zeta) that can push but not pull, integrated as
    the contact solve does it: sub-steps of `step` (h omega), the impulse
    (k d - c v_new) h with the dashpot implicit, then the drift."""
    x, v = 0.0, -1.0
    for _ in range(int(200.0 / step)):
        if x < 0:
            v = max(v, (v - step * x) / (1.0 + 2.0 * zeta * step))   # never pulls
        x += step * v
        if x >= 0 and v > 0:
            return v
    return 0.0


def damping_ratio_for_restitution(restitution: float, step: float = 1e-3) -> float:
    """The damping ratio that gives this restitution with sub-steps of h omega
    = step; the step is rounded to two significant digits, so that the
    variable fluid step does not solve this anew every time."""
    return _damping_ratio(float(restitution), float(f"{step:.2g}"))


@lru_cache(maxsize=1024)
def _damping_ratio(restitution: float, step: float) -> float:
    if restitution >= 1.0:
        return 0.0
    low, high = 0.0, 50.0
    if _impact_restitution(high, step) > restitution:
        return high
    for _ in range(40):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if _impact_restitution(middle, step) > restitution else (low, middle)
    return 0.5 * (low + high)


def _contact_parts(mesh) -> tuple[list, str]:
    """The convex parts fcl collides, and what they are: a concave piece
    (no convex decomposition without an extra package) enters as its hull."""
    from fsi.build.geometry import convex_parts          # trimesh, only once there is a mesh
    parts, description = convex_parts(mesh)
    if parts:
        return parts, description
    return [mesh.convex_hull], "convex hull of a concave mesh (its hollows are filled for contact)"


def _no_warm_start() -> dict[str, np.ndarray]:
    return {"pairs": np.zeros((0, 2), dtype=int), "points": np.zeros((0, 3)),
            "normal_n": np.zeros(0), "tangent_n": np.zeros((0, 3))}
