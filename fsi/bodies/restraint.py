"""A body's rig: linear springs and dampers on its centre of mass, and mass
that the rig moves with it along some axes only (a model on guide rails, as
in a wave flume's sway-heave-roll rig).

With X the centre of mass, X0 its position at t = 0 (where the springs are
at their rest length, or balance each other), V its velocity, all world
frame, the rig's force on the body is, along each world axis i,
    F_i = -k_i (X_i - X0_i) - c_i V_i                              (N; N/m in 2D)
acting at the centre of mass (no torque: the rig holds the body at an axle
through its centre of mass). It is evaluated from the state at the start of
the step, explicitly, which is stable while sqrt(k / m) dt and c dt / m
stay well below 1 (the flume section's rig: 1e-4 and 3e-5 per step).

Mass m_r carried along axis i (the rig's guide blocks, which move in sway
but not in heave) makes that axis's acceleration
    a_i = F_i,total / (m + m_r,i),
which the backend, integrating with the body's mass m, gets exactly when the
external force along that axis is scaled by m / (m + m_r,i). That is exact
only along an axis perpendicular to gravity (the backend's weight is m g,
not scaled), so an axis carrying mass must be horizontal: refused
otherwise. The scaling is backend-agnostic: every backend gets the same wrench.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsi.config import ConfigError


def _axis_values(value, name: str) -> np.ndarray:
    array = np.array(value, dtype=float).reshape(-1)
    if array.shape != (3,) or not np.isfinite(array).all() or (array < 0).any():
        raise ConfigError(f"BodyRig.{name} must be three finite numbers >= 0 (x, y, z), got {value!r}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class BodyRig:
    """stiffness_n_m      (3,) N/m along world x, y, z (N/m per metre of depth in 2D),
                       about the centre of mass's position at t = 0
    damping_n_s_m      (3,) N s/m along world x, y, z (per metre in 2D)
    carried_mass_kg    (3,) kg moved with the body along world x, y, z only (per metre in 2D)"""

    stiffness_n_m: tuple = (0.0, 0.0, 0.0)
    damping_n_s_m: tuple = (0.0, 0.0, 0.0)
    carried_mass_kg: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("stiffness_n_m", "damping_n_s_m", "carried_mass_kg"):
            object.__setattr__(self, name, _axis_values(getattr(self, name), name))

    def check_against_gravity(self, gravity_m_s2, what: str) -> None:
        """Mass carried along an axis with gravity on it cannot be modelled by scaling (module docstring)."""
        gravity = np.asarray(gravity_m_s2, dtype=float)
        loaded = (self.carried_mass_kg > 0) & (np.abs(gravity) > 0)
        if loaded.any():
            axis = "xyz"[int(np.argmax(loaded))]
            raise ConfigError(f"{what}: the rig carries mass along {axis}, which has gravity on it; "
                              f"carried mass is supported along horizontal axes only")


def rig_force(rig: BodyRig, position_m: np.ndarray, linear_velocity_m_s: np.ndarray,
              rest_position_m: np.ndarray) -> np.ndarray:
    """(3,) N, world frame (N/m in 2D): the springs' and dampers' force on the body."""
    return -rig.stiffness_n_m * (np.asarray(position_m) - rest_position_m) \
        - rig.damping_n_s_m * np.asarray(linear_velocity_m_s)


def carried_mass_scale(rig: BodyRig, body_mass_kg: float) -> np.ndarray:
    """(3,) [-]: the factor on each axis's external force that gives the body
    its acceleration with the rig's carried mass (module docstring)."""
    return body_mass_kg / (body_mass_kg + rig.carried_mass_kg)
