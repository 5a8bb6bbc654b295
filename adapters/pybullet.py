"""PyBullet backend (DIRECT mode, no GUI). The only module that imports pybullet.

Bodies: collision shape = the convex hull of the body's trimesh mesh where
the mesh is convex; a compound of the hulls of its pieces where it is made of
several convex pieces (a body built of boxes); and a convex decomposition
(PyBullet's built-in V-HACD) where a piece is concave, so that a car's wheel
arches or a U-shaped pontoon are hollow to other bodies. `collision_shapes`
says which each body got, and a decomposition is announced with a
ConvexDecompositionNotice warning. Shapes are expressed in the body's
principal frame, which is PyBullet's base frame (so its inertia is the
diagonal of principal moments, and fsi's orientation is the base's turned
back by the principal axes). Static geometry: the same shapes, mass 0.

Contact generation: each hull is handed to PyBullet as an OBJ file with
URDF_INITIALIZE_SAT_FEATURES and the engine runs with enableSAT, so that two
faces meeting get their whole contact patch (up to 4 points) in the first
step. A hull given as bare vertices gets no polyhedral features: Bullet's
GJK then finds one corner point per step, a face-to-face collision of two
boxes starts on a single corner, and the boxes leave it spinning at up to
10 rad/s with the wrong rebound (0.17 of the approach for e = 0).
contactSlop is 0 because Bullet counts the slop as contact: with the default
the impulse started before the faces touched and the rebound fell short of
the restitution by 10 % at dt = 1e-4 s (0.45 for e = 0.5).

Per fluid step: the SPH wrench is applied at the centre of mass in the world
frame and PyBullet steps dt, cut into sub-steps of at most max_substep_s.
PyBullet clears external forces after each stepSimulation, so the wrench is
applied again every call, as the protocol wants.

Combination rules: Bullet multiplies the two sides' friction and
restitution. Static geometry gets 1 for both, so a body against a wall uses
its own values and two bodies use the products; the built-in backend
follows the same rules.

Locked degrees of freedom are enforced by projection after every step
(PyBullet's base has no per-axis locks): locked velocity components are
zeroed, locked coordinates and rotations reset to their values at the start.
Quaternions: PyBullet's (x, y, z, w) are converted to fsi's (w, x, y, z).
"""
from __future__ import annotations

import math
import os
import sys
import tempfile
import warnings
from contextlib import contextmanager
from dataclasses import fields
from pathlib import Path

import numpy as np

from fsi.bodies.types import BodyState, RigidBodySpec, Wrench
from fsi.config import ConfigError
from fsi.build.geometry import convex_parts
from fsi.bodies.rotation import conjugate, from_matrix, from_rotation_vector, multiply, normalised

#: what a checkpoint keeps of each body
BODY_STATE_FIELDS = tuple(f.name for f in fields(BodyState))

try:
    import pybullet
except ImportError as error:
    raise ImportError("the pybullet backend needs pybullet: pip install pybullet") from error


class ConvexDecompositionNotice(UserWarning):
    """A concave body collides as a compound of convex parts (V-HACD), not as its hull."""


def _xyzw(q_wxyz) -> list[float]:
    w, x, y, z = q_wxyz
    return [x, y, z, w]


def _wxyz(q_xyzw) -> np.ndarray:
    x, y, z, w = q_xyzw
    return np.array([w, x, y, z])


def _write_objects(path: Path, meshes) -> None:
    """Meshes as the objects of one OBJ file (vertex indices run on across objects)."""
    lines, offset = [], 1
    for k, mesh in enumerate(meshes):
        lines.append(f"o part{k}")
        lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(mesh.vertices)]
        lines += [f"f {a + offset} {b + offset} {c + offset}" for a, b, c in np.asarray(mesh.faces)]
        offset += len(mesh.vertices)
    path.write_text("\n".join(lines) + "\n")


@contextmanager
def _quiet_stdout():
    """Silence what C code writes to file descriptor 1 for the duration."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:                                    # no descriptor 1 (embedded use): nothing to hide
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class PyBulletAdapter:
    name = "pybullet"
    #: Bullet keeps convex shapes apart by this margin; its default (a few mm)
    #: would lift a stack of boxes by a margin per layer
    collision_margin_m = 1e-4

    def __init__(self, gravity_m_s2=(0.0, 0.0, -9.81), max_substep_s: float = 5e-4):
        if not max_substep_s > 0:
            raise ConfigError(f"max_substep_s must be positive, got {max_substep_s!r}")
        self.max_substep_s = max_substep_s
        self.client = pybullet.connect(pybullet.DIRECT)
        pybullet.setGravity(*[float(g) for g in gravity_m_s2], physicsClientId=self.client)
        # restitution applies at any approach speed, as in the built-in backend
        pybullet.setPhysicsEngineParameter(restitutionVelocityThreshold=0.0, numSolverIterations=100,
                                           enableSAT=1, contactSlop=0.0, physicsClientId=self.client)
        self._ids: list[int] = []
        self._specs: list[RigidBodySpec] = []
        self._inertial: list[np.ndarray] = []       # principal-axes quaternion (w, x, y, z), body frame
        self._start: list[BodyState] = []
        self._wrenches: list[Wrench] = []
        self._statics: list[int] = []
        self._held: set[int] = set()
        #: body or structure name -> "convex hull", "N convex parts (its connected
        #: components)" or "convex decomposition (V-HACD, N parts)"
        self.collision_shapes: dict[str, str] = {}

    def __del__(self):
        try:
            pybullet.disconnect(physicsClientId=self.client)
        except Exception:
            pass

    # -- the adapter protocol ------------------------------------------------
    @property
    def body_count(self) -> int:
        return len(self._ids)

    def add_body(self, spec: RigidBodySpec) -> int:
        if spec.geometry is None:
            raise ConfigError(f"body {spec.name!r} has no geometry: PyBullet needs its mesh for a collision shape")
        centre = spec.mass.centre_of_mass_m
        moments, axes = np.linalg.eigh(spec.mass.inertia_kg_m2)
        if np.linalg.det(axes) < 0:
            axes[:, 2] *= -1.0
        inertial = from_matrix(axes)
        # PyBullet's base frame is the principal frame: its inertia is then the
        # diagonal, and the hull is given in that frame
        local = spec.geometry.copy()
        local.vertices = (np.asarray(local.vertices) - centre) @ axes
        shape, description = self._body_shape(local)
        self.collision_shapes[spec.name] = description
        body = pybullet.createMultiBody(baseMass=spec.mass.mass_kg, baseCollisionShapeIndex=shape,
                                        basePosition=centre.tolist(),
                                        baseOrientation=_xyzw(multiply(spec.initial_state.orientation_wxyz, inertial)),
                                        baseInertialFramePosition=[0, 0, 0],
                                        physicsClientId=self.client)
        pybullet.changeDynamics(body, -1, localInertiaDiagonal=moments.tolist(), lateralFriction=spec.friction,
                                restitution=spec.restitution, linearDamping=0.0, angularDamping=0.0,
                                rollingFriction=0.0, spinningFriction=0.0, frictionAnchor=1,
                                # contacts only once touching: speculative ones took energy from impacts
                                # (rebound 0.25 instead of 0.5 in a face-to-face collision)
                                contactProcessingThreshold=0.0,
                                collisionMargin=self.collision_margin_m,
                                # a body at rest must still feel the fluid's wrench: Bullet would
                                # put it to sleep and ignore external forces
                                activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
                                physicsClientId=self.client)
        self._ids.append(body)
        self._specs.append(spec)
        self._inertial.append(inertial)
        self._start.append(spec.initial_state)
        self._wrenches.append(Wrench.zero())
        self.set_state(len(self._ids) - 1, spec.initial_state)
        return len(self._ids) - 1

    def add_static(self, name: str, geometry) -> None:
        shape, self.collision_shapes[name] = self._body_shape(geometry)
        static = pybullet.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, physicsClientId=self.client)
        pybullet.changeDynamics(static, -1, lateralFriction=1.0, restitution=1.0,
                                collisionMargin=self.collision_margin_m, physicsClientId=self.client)
        self._statics.append(static)

    def apply_wrench(self, body: int, wrench: Wrench) -> None:
        self._check(body)
        self._wrenches[body] = wrench

    def set_held(self, body: int, held: bool) -> None:
        """A held body is static in Bullet (mass 0: not integrated, and never
        tested against the static geometry) until released (fsi.bodies.coupling's
        asleep-until-wet bodies)."""
        self._check(body)
        if held == (body in self._held):
            return
        spec = self._specs[body]
        if held:
            self._held.add(body)
            pybullet.changeDynamics(self._ids[body], -1, mass=0.0, physicsClientId=self.client)
        else:
            self._held.discard(body)
            moments = np.linalg.eigvalsh(spec.mass.inertia_kg_m2)
            pybullet.changeDynamics(self._ids[body], -1, mass=spec.mass.mass_kg, localInertiaDiagonal=moments.tolist(),
                                    activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
                                    physicsClientId=self.client)

    def step(self, dt: float) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"rigid-body step must be positive, got dt = {dt!r}")
        substeps = max(1, int(math.ceil(dt / self.max_substep_s - 1e-9)))
        pybullet.setPhysicsEngineParameter(fixedTimeStep=dt / substeps, numSubSteps=0, physicsClientId=self.client)
        for _ in range(substeps):
            for index, body in enumerate(self._ids):
                if index in self._held:
                    continue
                wrench = self._wrenches[index]
                position, _ = pybullet.getBasePositionAndOrientation(body, physicsClientId=self.client)
                pybullet.applyExternalForce(body, -1, wrench.force_n.tolist(), list(position),
                                            pybullet.WORLD_FRAME, physicsClientId=self.client)
                pybullet.applyExternalTorque(body, -1, wrench.torque_n_m.tolist(), pybullet.WORLD_FRAME,
                                             physicsClientId=self.client)
            pybullet.stepSimulation(physicsClientId=self.client)
            for index in range(len(self._ids)):
                if index not in self._held:
                    self._project(index)

    def state(self, body: int) -> BodyState:
        self._check(body)
        position, orientation = pybullet.getBasePositionAndOrientation(self._ids[body], physicsClientId=self.client)
        velocity, omega = pybullet.getBaseVelocity(self._ids[body], physicsClientId=self.client)
        # PyBullet reports the inertial (principal-axes) frame; fsi's body frame is turned back from it
        q = normalised(multiply(_wxyz(orientation), conjugate(self._inertial[body])))
        return BodyState(position_m=position, orientation_wxyz=q, linear_velocity_m_s=velocity,
                         angular_velocity_rad_s=omega)

    # -- checkpoints (fsi.run.checkpoint) -----------------------------------------
    def save_state(self) -> dict[str, np.ndarray]:
        """Every body's BodyState; a restart resets Bullet to them (its
        contact cache starts anew, so a restart is not bit for bit)."""
        states = [self.state(i) for i in range(len(self._ids))]
        return {f"state_{key}": np.array([getattr(s, key) for s in states]).reshape(len(states), -1)
                for key in BODY_STATE_FIELDS}

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        count = len(arrays["state_position_m"])
        if count != len(self._ids):
            raise ConfigError(f"the checkpoint holds {count} bodies, this case {len(self._ids)}")
        for i in range(count):
            self.set_state(i, BodyState(**{key: arrays[f"state_{key}"][i] for key in BODY_STATE_FIELDS}))

    def set_state(self, body: int, state: BodyState) -> None:
        self._check(body)
        pybullet.resetBasePositionAndOrientation(
            self._ids[body], state.position_m.tolist(),
            _xyzw(multiply(state.orientation_wxyz, self._inertial[body])), physicsClientId=self.client)
        dofs = self._specs[body].dofs
        pybullet.resetBaseVelocity(self._ids[body], (state.linear_velocity_m_s * np.array(dofs.translation)).tolist(),
                                   (state.angular_velocity_rad_s * np.array(dofs.rotation)).tolist(),
                                   physicsClientId=self.client)

    # -- helpers ---------------------------------------------------------------
    def _body_shape(self, mesh) -> tuple[int, str]:
        """A body's or structure's collision shape from its mesh (in the shape's
        frame), and what it is: the hulls of its convex pieces
        (fsi.build.geometry.convex_parts), else a V-HACD decomposition."""
        parts, description = convex_parts(mesh)
        if not parts:
            return self._decomposed_shape(mesh)
        with tempfile.TemporaryDirectory(prefix="fsi-pybullet-") as folder:
            path = Path(folder) / "hulls.obj"
            _write_objects(path, [part.convex_hull for part in parts])
            return self._shape_from_file(path), description

    def _decomposed_shape(self, mesh) -> tuple[int, str]:
        """A concave mesh as the convex parts PyBullet's V-HACD finds, announced."""
        with tempfile.TemporaryDirectory(prefix="fsi-pybullet-") as folder:
            source, parts_file = Path(folder) / "body.obj", Path(folder) / "parts.obj"
            mesh.export(source)
            with _quiet_stdout():                      # V-HACD prints its progress from C
                pybullet.vhacd(str(source), str(parts_file), str(Path(folder) / "vhacd.log"),
                               physicsClientId=self.client)
            count = sum(line.startswith("o ") for line in parts_file.read_text().splitlines())
            description = f"convex decomposition (V-HACD, {count} parts)"
            warnings.warn(f"a concave body collides on PyBullet as a {description}", ConvexDecompositionNotice,
                          stacklevel=4)
            return self._shape_from_file(parts_file), description

    def _shape_from_file(self, path: Path) -> int:
        """PyBullet's shape for an OBJ file, one convex hull per object (a
        compound when there are several), with the polyhedral (SAT) features
        that PyBullet builds only for a shape read from a file."""
        return pybullet.createCollisionShape(pybullet.GEOM_MESH, fileName=str(path),
                                             flags=pybullet.URDF_INITIALIZE_SAT_FEATURES,
                                             physicsClientId=self.client)

    def _check(self, body: int) -> None:
        if not 0 <= body < len(self._ids):
            raise ConfigError(f"no body with index {body}; {len(self._ids)} registered")

    def _project(self, index: int) -> None:
        dofs = self._specs[index].dofs
        if all(dofs.translation) and all(dofs.rotation):
            return
        state = self.state(index)
        start = self._start[index]
        free_t = np.array(dofs.translation, dtype=float)
        free_r = np.array(dofs.rotation, dtype=float)
        position = np.where(free_t > 0, state.position_m, start.position_m)
        if free_r.sum() == 0:
            orientation = start.orientation_wxyz
        elif free_r.sum() == 1:
            axis = int(np.argmax(free_r))
            # the turn since the start, kept about the free axis only
            turn = multiply(state.orientation_wxyz, conjugate(start.orientation_wxyz))
            angle = 2.0 * math.atan2(turn[1 + axis], turn[0])
            rotation_vector = np.zeros(3)
            rotation_vector[axis] = angle
            orientation = multiply(from_rotation_vector(rotation_vector), start.orientation_wxyz)
        else:
            orientation = state.orientation_wxyz
        self.set_state(index, BodyState(position, orientation, state.linear_velocity_m_s * free_t,
                                        state.angular_velocity_rad_s * free_r))
