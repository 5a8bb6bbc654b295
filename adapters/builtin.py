"""The built-in rigid-body backend: a second-order, symplectic quaternion
integrator (no contact yet).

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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsi.bodies import BodyState, RigidBodySpec, Wrench
from fsi.config import ConfigError
from fsi.rotation import from_matrix, from_rotation_vector, multiply, normalised, to_matrix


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

    @property
    def translation_free(self) -> np.ndarray:
        return np.array(self.spec.dofs.translation, dtype=float)

    @property
    def rotation_free(self) -> np.ndarray:
        return np.array(self.spec.dofs.rotation, dtype=float)

    def world_inertia(self) -> np.ndarray:
        rotation = to_matrix(self.orientation)
        return rotation @ self.spec.mass.inertia_kg_m2 @ rotation.T

    def angular_velocity(self, angular_momentum: np.ndarray) -> np.ndarray:
        free = self.rotation_free
        if free.sum() == 0:
            return np.zeros(3)
        if free.sum() == 1:
            axis = int(np.argmax(free))
            omega = np.zeros(3)
            omega[axis] = angular_momentum[axis] / self.world_inertia()[axis, axis]
            return omega
        return np.linalg.solve(self.world_inertia(), angular_momentum)


class BuiltinAdapter:
    """Quaternion rigid-body integrator; see the module docstring."""

    name = "builtin"

    def __init__(self, gravity_m_s2=(0.0, 0.0, -9.81)):
        self.gravity = np.asarray(gravity_m_s2, dtype=float)
        self._bodies: list[_Body] = []
        self._statics: list[tuple[str, object]] = []

    # -- the adapter protocol ------------------------------------------------
    def add_body(self, spec: RigidBodySpec) -> int:
        moments, axes = np.linalg.eigh(spec.mass.inertia_kg_m2)
        if np.linalg.det(axes) < 0:
            axes[:, 2] *= -1.0          # a proper rotation, so body-axis flows compose
        body = _Body(spec=spec, principal_moments=moments, principal_axes=axes,
                     position=spec.initial_state.position_m.copy(),
                     orientation=spec.initial_state.orientation_wxyz.copy(),
                     velocity=np.zeros(3), angular_momentum=np.zeros(3), wrench=Wrench.zero())
        self._bodies.append(body)
        self.set_state(len(self._bodies) - 1, spec.initial_state)
        return len(self._bodies) - 1

    def add_static(self, name: str, geometry) -> None:
        self._statics.append((name, geometry))

    def apply_wrench(self, body: int, wrench: Wrench) -> None:
        self._body(body).wrench = wrench

    def step(self, dt: float) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"rigid-body step must be positive, got dt = {dt!r}")
        for body in self._bodies:
            self._step_body(body, dt)

    def state(self, body: int) -> BodyState:
        b = self._body(body)
        # best estimate at the integer time: the half-step values pushed on by
        # half a step with the wrench of the step just taken
        velocity, angular_momentum = self._kick(b, 0.5 * b.last_dt)
        return BodyState(position_m=b.position, orientation_wxyz=b.orientation,
                         linear_velocity_m_s=velocity,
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

    def _step_body(self, body: _Body, dt: float) -> None:
        # finish the previous step and start this one: two half kicks
        body.velocity, body.angular_momentum = self._kick(body, 0.5 * (body.last_dt + dt))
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
        axes = body.principal_axes
        # orientation of the principal frame: world <- principal
        q_axes = from_matrix(axes)
        q = multiply(body.orientation, q_axes)
        # angular momentum in the principal frame
        pi = to_matrix(q).T @ body.angular_momentum
        moments = body.principal_moments
        for axis, fraction in ((0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)):
            angle = fraction * dt * pi[axis] / moments[axis]
            rotation_vector = np.zeros(3)
            rotation_vector[axis] = angle
            step = from_rotation_vector(rotation_vector)
            q = multiply(q, step)                      # turn about the body axis
            pi = to_matrix(step).T @ pi                # L fixed in the world turns the other way in the body
        q = normalised(q)
        return normalised(multiply(q, _conjugate(q_axes)))


def _conjugate(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])

