"""Rigid bodies as the fluid sees them: their mass properties, their state,
the wrench the fluid puts on them, and the adapter protocol that any
rigid-body backend implements (SPlisHSPlasH-style: get/set state, add a
wrench, step). `fsi` never imports a backend; `fsi.bodies.backends` loads one by name.

Frames: every vector here is in the world frame unless its name says body.
The body frame has its origin at the centre of mass and, at t = 0, the
world's axes: a body's geometry is given where it stands at the start.
Quaternions are (w, x, y, z), scalar first, rotating body into world
(see fsi.bodies.rotation). In 2D runs (x-z plane) masses, forces and inertias are per
metre of depth along y.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from fsi.config import ConfigError
from fsi.bodies.rotation import IDENTITY, normalised


def _vector(value, name: str, size: int = 3) -> np.ndarray:
    array = np.array(value, dtype=float).reshape(-1)
    if array.shape != (size,) or not np.isfinite(array).all():
        raise ConfigError(f"{name} must be {size} finite numbers, got {value!r}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class MassProperties:
    """mass_kg            kg (per metre of depth in 2D)
    centre_of_mass_m   (3,) m, world frame at t = 0
    inertia_kg_m2      (3, 3) kg m^2 about the centre of mass, body frame
                       (per metre of depth in 2D)"""

    mass_kg: float
    centre_of_mass_m: np.ndarray
    inertia_kg_m2: np.ndarray

    def __post_init__(self):
        if not (np.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ConfigError(f"body mass must be positive, got {self.mass_kg!r} kg")
        object.__setattr__(self, "centre_of_mass_m", _vector(self.centre_of_mass_m, "centre_of_mass_m"))
        inertia = np.array(self.inertia_kg_m2, dtype=float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise ConfigError("inertia_kg_m2 must be a finite 3 x 3 matrix")
        if not np.allclose(inertia, inertia.T, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(inertia).max())):
            raise ConfigError("inertia_kg_m2 must be symmetric")
        if np.linalg.eigvalsh(inertia).min() <= 0:
            raise ConfigError(f"inertia_kg_m2 must be positive definite, got principal moments "
                              f"{np.linalg.eigvalsh(inertia).tolist()}")
        inertia.setflags(write=False)
        object.__setattr__(self, "inertia_kg_m2", inertia)


@dataclass(frozen=True)
class BodyState:
    """position_m              (3,) m, centre of mass, world frame
    orientation_wxyz        (4,) unit quaternion (w, x, y, z), body -> world
    linear_velocity_m_s     (3,) m/s, of the centre of mass, world frame
    angular_velocity_rad_s  (3,) rad/s, world frame"""

    position_m: np.ndarray
    orientation_wxyz: np.ndarray = field(default_factory=lambda: IDENTITY.copy())
    linear_velocity_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        object.__setattr__(self, "position_m", _vector(self.position_m, "position_m"))
        q = normalised(_vector(self.orientation_wxyz, "orientation_wxyz", 4))
        q.setflags(write=False)
        object.__setattr__(self, "orientation_wxyz", q)
        object.__setattr__(self, "linear_velocity_m_s", _vector(self.linear_velocity_m_s, "linear_velocity_m_s"))
        object.__setattr__(self, "angular_velocity_rad_s",
                           _vector(self.angular_velocity_rad_s, "angular_velocity_rad_s"))


@dataclass(frozen=True)
class Wrench:
    """force_n     (3,) N, at the centre of mass, world frame (N/m in 2D)
    torque_n_m  (3,) N m, about the centre of mass, world frame (N m/m in 2D)"""

    force_n: np.ndarray
    torque_n_m: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "force_n", _vector(self.force_n, "force_n"))
        object.__setattr__(self, "torque_n_m", _vector(self.torque_n_m, "torque_n_m"))

    @classmethod
    def zero(cls) -> "Wrench":
        return cls(np.zeros(3), np.zeros(3))


@dataclass(frozen=True)
class DegreesOfFreedom:
    """Which motions a backend lets a body have: translation along and rotation
    about the world axes x, y, z (True = free)."""

    translation: tuple[bool, bool, bool] = (True, True, True)
    rotation: tuple[bool, bool, bool] = (True, True, True)

    def __post_init__(self):
        for name in ("translation", "rotation"):
            value = tuple(bool(v) for v in getattr(self, name))
            if len(value) != 3:
                raise ConfigError(f"DegreesOfFreedom.{name} has three flags (x, y, z)")
            object.__setattr__(self, name, value)
        if sum(self.rotation) == 2:
            raise ConfigError("lock no rotation axis, two, or all three: a body free to turn "
                              "about exactly two world axes is not supported")

    @classmethod
    def free(cls) -> "DegreesOfFreedom":
        return cls()

    @classmethod
    def planar_xz(cls) -> "DegreesOfFreedom":
        """What a 2D run allows: moves in x and z, turns about y."""
        return cls((True, False, True), (False, True, False))

    @classmethod
    def heave_only(cls) -> "DegreesOfFreedom":
        return cls((False, False, True), (False, False, False))

    def restricted_to_plane(self) -> "DegreesOfFreedom":
        plane = self.planar_xz()
        return DegreesOfFreedom(tuple(a and b for a, b in zip(self.translation, plane.translation)),
                                tuple(a and b for a, b in zip(self.rotation, plane.rotation)))


#: the largest Coulomb coefficient accepted: rubber on dry concrete is about
#: 1, and nothing in a flood comes near 2
MAX_FRICTION = 2.0


@dataclass(frozen=True)
class RigidBodySpec:
    """What a backend needs to know about a free body.

    geometry: a trimesh.Trimesh in world coordinates at t = 0, for contact
    (backends without contact ignore it); friction and restitution [-] are
    used by backends that resolve contact."""

    name: str
    mass: MassProperties
    initial_state: BodyState
    dofs: DegreesOfFreedom = field(default_factory=DegreesOfFreedom)
    geometry: Any = None
    friction: float = 0.5
    restitution: float = 0.0
    #: held at its initial pose, with no coupling, contact or backend work, until
    #: fluid or an awake body comes within a kernel support of it (a parked car
    #: before the flood); it must start at rest where it can stand
    asleep_until_wet: bool = False
    #: [s] held at its initial pose as above, the fluid flowing round it as round
    #: a wall, until this simulated time (DualSPHysics's FtPause: a body let go
    #: into a flow already set up); 0: free from the start. With
    #: asleep_until_wet it wakes at the later of the two
    held_until_s: float = 0.0
    #: water that enters the body (fsi.bodies.flooding.FloodedInterior; a car's
    #: cabin), its weight added to the fluid's wrench; None: a sealed body
    flooding: Any = None
    #: how the body meets walls and other bodies: True, by the DBC repulsion of
    #: its particles (fsi.sph.contact_kernel) and the backend's contact; False,
    #: by the backend's contact on the meshes alone, so that it rests on its
    #: geometry and Coulomb friction acts (a car on a floor: DBC alone holds
    #: a body about dp/2 above the wall, where no mesh contact, and so no
    #: friction, ever acts); its particles then take only the walls' pressure
    #: (the water's, carried by the wall particles under a thin gap)
    contact_by_particles: bool = True
    #: springs, dampers and carried mass on the centre of mass (fsi.bodies.restraint.BodyRig:
    #: a flume model's rig); None: a free body
    rig: Any = None

    def __post_init__(self):
        if not np.allclose(self.initial_state.position_m, self.mass.centre_of_mass_m):
            raise ConfigError(f"body {self.name!r}: the initial position must be the centre of mass "
                              f"{self.mass.centre_of_mass_m.tolist()}, got {self.initial_state.position_m.tolist()}")
        if self.asleep_until_wet and (np.any(self.initial_state.linear_velocity_m_s != 0)
                                      or np.any(self.initial_state.angular_velocity_rad_s != 0)):
            raise ConfigError(f"body {self.name!r}: a body asleep until wet must start at rest")
        if not (math.isfinite(self.held_until_s) and self.held_until_s >= 0):
            raise ConfigError(f"body {self.name!r}: held_until_s must be a time >= 0 [s], got {self.held_until_s!r}")
        if self.held_until_s > 0 and (np.any(self.initial_state.linear_velocity_m_s != 0)
                                      or np.any(self.initial_state.angular_velocity_rad_s != 0)):
            raise ConfigError(f"body {self.name!r}: a body held until a time must start at rest")
        if not (0 <= self.friction <= MAX_FRICTION) or not (0 <= self.restitution <= 1):
            raise ConfigError(f"body {self.name!r}: friction must be in [0, {MAX_FRICTION:g}] and restitution in "
                              f"[0, 1], got {self.friction!r} and {self.restitution!r}")
        if self.rig is not None:
            from fsi.bodies.restraint import BodyRig
            if not isinstance(self.rig, BodyRig):
                raise ConfigError(f"body {self.name!r}: rig must be a fsi.bodies.restraint.BodyRig, "
                                  f"got {type(self.rig).__name__}")
        if not self.contact_by_particles and self.geometry is None:
            raise ConfigError(f"body {self.name!r}: contact by the backend alone needs its geometry")


@runtime_checkable
class RigidBodyAdapter(Protocol):
    """A rigid-body backend. Gravity is given to the backend when it is made and
    acts on each body's real mass; the fluid's share arrives as wrenches."""

    name: str

    @property
    def body_count(self) -> int:
        """How many bodies have been added."""

    def add_body(self, spec: RigidBodySpec) -> int:
        """Register a free body; returns its index (0, 1, ... in call order)."""

    def add_static(self, name: str, geometry: Any) -> None:
        """Immovable geometry (floor, walls, obstacles) that bodies may hit."""

    def apply_wrench(self, body: int, wrench: Wrench) -> None:
        """The external (fluid) wrench on `body`, held constant over the next step."""

    def step(self, dt: float) -> None:
        """Advance every body by dt [s]."""

    def state(self, body: int) -> BodyState:
        """The body's state at the end of the last step."""

    def set_state(self, body: int, state: BodyState) -> None:
        """Overwrite a body's state (restarts, tests)."""

    def set_held(self, body: int, held: bool) -> None:
        """Hold a body where set_state put it (held=True: no integration, no
        contact tests against the static geometry) or release it: the
        coupling holds bodies that sleep until the water reaches them."""

    def save_state(self) -> dict[str, np.ndarray]:
        """Everything a restart needs to continue every body's motion (arrays
        by name; a backend whose integrator keeps more than BodyState, e.g.
        half-step momenta, keeps that too)."""

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Put back what save_state gave, into a backend with the same bodies."""


#: what RigidBodyAdapter asks of a backend, by name
PROTOCOL_MEMBERS = ("name", "body_count", "add_body", "add_static", "apply_wrench", "step", "state", "set_state",
                    "set_held", "save_state", "load_state")


def require_protocol(adapter) -> None:
    """A ConfigError naming what a backend lacks of RigidBodyAdapter."""
    missing = [member for member in PROTOCOL_MEMBERS if not hasattr(adapter, member)]
    if missing:
        raise ConfigError(f"backend {getattr(adapter, 'name', type(adapter).__name__)!r} does not implement "
                          f"fsi.bodies.types.RigidBodyAdapter: it lacks {', '.join(missing)}")
