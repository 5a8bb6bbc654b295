"""Prescribed rigid motion of boundary groups (a gate lifted at a given
speed, a piston paddle following x(t), a flap turning about a hinge).

A law gives, at time t, the state of the group's reference point: where it
is, how the group has turned since t = 0, and its velocities (a BodyState).
The group's particles then follow the same rigid kinematics as free bodies
(seed Eq. 15, fsi.bodies.coupling.place_rigid_group); the reference point of a
translation law is the world origin, of a rotation its pivot.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from fsi.bodies.types import BodyState
from fsi.bodies.rotation import from_rotation_vector


class PrescribedMotion(Protocol):
    #: (3,) m, the reference point at t = 0, world frame
    reference_point_m: tuple[float, float, float]

    def state(self, time_s: float) -> BodyState:
        """Pose and velocity of the reference point at time t."""


@dataclass(frozen=True)
class ConstantVelocityAfter:
    """Still until start_s, then translating at velocity_m_s (a lifted gate)."""

    velocity_m_s: tuple[float, float, float]
    start_s: float = 0.0
    reference_point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def state(self, time_s: float) -> BodyState:
        velocity = np.asarray(self.velocity_m_s, dtype=float)
        moving = time_s >= self.start_s
        return BodyState(position_m=np.asarray(self.reference_point_m) + velocity * max(0.0, time_s - self.start_s),
                         linear_velocity_m_s=velocity if moving else np.zeros(3))


@dataclass(frozen=True)
class TabulatedTranslation:
    """Displacement from the start position as a function of time (a piston
    paddle); velocity by central difference."""

    displacement_m: Callable[[float], np.ndarray]
    difference_step_s: float = 1e-6
    reference_point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def state(self, time_s: float) -> BodyState:
        e = self.difference_step_s
        displacement = np.asarray(self.displacement_m(time_s), dtype=float)
        velocity = (np.asarray(self.displacement_m(time_s + e), dtype=float)
                    - np.asarray(self.displacement_m(time_s - e), dtype=float)) / (2 * e)
        return BodyState(position_m=np.asarray(self.reference_point_m) + displacement, linear_velocity_m_s=velocity)


@dataclass(frozen=True)
class SteadyRotation:
    """Turning about a fixed pivot at a constant angular velocity from start_s
    (a flap, a rotating gate)."""

    pivot_m: tuple[float, float, float]
    angular_velocity_rad_s: tuple[float, float, float]
    start_s: float = 0.0

    @property
    def reference_point_m(self) -> tuple[float, float, float]:
        return self.pivot_m

    def state(self, time_s: float) -> BodyState:
        omega = np.asarray(self.angular_velocity_rad_s, dtype=float)
        turning = time_s >= self.start_s
        return BodyState(position_m=self.pivot_m,
                         orientation_wxyz=from_rotation_vector(omega * max(0.0, time_s - self.start_s)),
                         angular_velocity_rad_s=omega if turning else np.zeros(3))
