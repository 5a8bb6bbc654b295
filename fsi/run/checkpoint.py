"""Checkpoints: the complete state of a run in one HDF5 file, so that a run
killed at any moment continues from its last checkpoint.

RUN_DIR/checkpoint.h5 (replaced atomically: written as checkpoint.h5.partial,
synced, renamed; a kill mid-write leaves the previous checkpoint whole)
  /                  attrs: format, run (JSON: what to rebuild: kind, name, config or
                     scheme and dp, adapter, output interval, starting particles),
                     simulation (JSON: time_s, step_count, counters, next frame
                     time, the integrator's step count)
  /particles/NAME    every ParticleState array, in the run's present row order
  /bodies/NAME       the backend's own state (RigidBodyAdapter.save_state):
                     the built-in backend's half-step momenta, PyBullet's
                     body states
  /coupling/NAME     the last fluid and contact wrenches, the pose each rigid
                     group's particles were last placed at
  /observers         the instruments' and recorders' rows so far (pickled:
                     plain lists of numbers and arrays)

The case itself (geometry, parameters) is not stored: it is rebuilt from
the run's config, which is deterministic, and then overwritten with the
state above.
"""
from __future__ import annotations

import json
import os
import pickle
import time as wallclock
from dataclasses import dataclass, fields
from pathlib import Path

import h5py
import numpy as np

from fsi.config import ConfigError
from fsi.sph.particles import FIELD_DTYPES, ParticleState

FILE_NAME = "checkpoint.h5"
FORMAT = 1


@dataclass(frozen=True)
class CheckpointPolicy:
    """When to write a checkpoint: every `every_steps` steps and/or every
    `every_wall_s` seconds of wall-clock time (None: never by that rule)."""

    every_steps: int | None = None
    every_wall_s: float | None = 60.0

    def __post_init__(self):
        if self.every_steps is not None and self.every_steps < 1:
            raise ConfigError(f"checkpoint every_steps must be at least 1, got {self.every_steps}")
        if self.every_wall_s is not None and not self.every_wall_s > 0:
            raise ConfigError(f"checkpoint every_wall_s must be positive, got {self.every_wall_s}")


class Checkpointer:
    """Writes checkpoints of a running Simulation when its policy says so.

    run: JSON-able description of how to rebuild the run (kind, name,
    config, adapter, ...); observers: objects with checkpoint_state() and
    restore_state(state) whose rows must survive a restart."""

    def __init__(self, run_dir: str | Path, policy: CheckpointPolicy, run: dict, observers=()):
        self.path = Path(run_dir) / FILE_NAME
        self.policy = policy
        self.run = run
        self.observers = list(observers)
        self._last_step = None
        self._last_wall = wallclock.monotonic()

    def due(self, simulation) -> bool:
        if self._last_step is None:
            self._last_step = simulation.step_count
        p = self.policy
        by_steps = p.every_steps is not None and simulation.step_count - self._last_step >= p.every_steps
        by_wall = p.every_wall_s is not None and wallclock.monotonic() - self._last_wall >= p.every_wall_s
        return by_steps or by_wall

    def save(self, simulation, writer=None) -> None:
        """The output first (so the run file holds everything up to this
        time), then the checkpoint, atomically."""
        if writer is not None:
            writer.flush_series()
        save(self.path, simulation, self.run, [o.checkpoint_state() for o in self.observers])
        self._last_step = simulation.step_count
        self._last_wall = wallclock.monotonic()


def save(path: Path, simulation, run: dict, observer_states: list) -> None:
    partial = path.with_name(path.name + ".partial")
    with h5py.File(partial, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["run"] = json.dumps(run)
        f.attrs["simulation"] = json.dumps(simulation.checkpoint_scalars())
        particles = f.create_group("particles")
        for field_ in fields(simulation.state):
            particles.create_dataset(field_.name, data=getattr(simulation.state, field_.name))
        for name, arrays in (("bodies", _adapter_state(simulation)), ("coupling", simulation.coupling.save_state()),
                             ("pair_list", simulation.pair_list_arrays()),
                             ("ghost_list", simulation.ghost_list_arrays())):
            group = f.create_group(name)
            for key, value in arrays.items():
                group.create_dataset(key, data=value)
        f.create_dataset("observers", data=np.void(pickle.dumps(observer_states)))
        f.create_dataset("excluded_log", data=np.void(pickle.dumps(simulation.excluded_log)))
        f.flush()
        os.fsync(f.id.get_vfd_handle())
    os.replace(partial, path)


def _adapter_state(simulation) -> dict[str, np.ndarray]:
    adapter = simulation.coupling.adapter
    return {} if adapter is None else adapter.save_state()


@dataclass
class Checkpoint:
    """A checkpoint read back: what `restore` puts into a fresh Simulation."""

    path: Path
    run: dict
    scalars: dict
    particles: dict[str, np.ndarray]
    bodies: dict[str, np.ndarray]
    coupling: dict[str, np.ndarray]
    pair_list: dict[str, np.ndarray]
    ghost_list: dict[str, np.ndarray]
    observer_states: list
    excluded_log: list

    @property
    def time_s(self) -> float:
        return float(self.scalars["time_s"])


def load(run_dir: str | Path) -> Checkpoint:
    run_dir = Path(run_dir)
    path = run_dir / FILE_NAME if run_dir.is_dir() else run_dir
    if not path.exists():
        raise ConfigError(f"{path.parent} holds no checkpoint ({FILE_NAME}): the run stopped before its first "
                          "checkpoint, or was not written with checkpoints; start it again with fsi run")
    try:
        with h5py.File(path, "r") as f:
            if int(f.attrs.get("format", -1)) != FORMAT:
                raise ConfigError(f"{path} is checkpoint format {f.attrs.get('format')}, this fsi reads {FORMAT}")
            return Checkpoint(path=path, run=json.loads(f.attrs["run"]), scalars=json.loads(f.attrs["simulation"]),
                              particles={k: v[...] for k, v in f["particles"].items()},
                              bodies={k: v[...] for k, v in f["bodies"].items()},
                              coupling={k: v[...] for k, v in f["coupling"].items()},
                              # absent in a checkpoint of a case without a pair list: found anew
                              pair_list={k: v[...] for k, v in f["pair_list"].items()} if "pair_list" in f else {},
                              ghost_list={k: v[...] for k, v in f["ghost_list"].items()} if "ghost_list" in f else {},
                              observer_states=pickle.loads(f["observers"][()].tobytes()),
                              excluded_log=pickle.loads(f["excluded_log"][()].tobytes()))
    except OSError as error:
        raise ConfigError(f"{path} cannot be read as a checkpoint: {error}") from None


def restore(simulation, checkpoint: Checkpoint, observers=()) -> None:
    """Put the checkpoint's state into a Simulation built from the same case."""
    simulation.state = ParticleState(**{f.name: np.asarray(checkpoint.particles[f.name], dtype=FIELD_DTYPES[f.name])
                                        for f in fields(ParticleState)})
    simulation.case.state = simulation.state
    simulation.restore_scalars(checkpoint.scalars)
    simulation.excluded_log = checkpoint.excluded_log
    adapter = simulation.coupling.adapter
    bodies = dict(checkpoint.bodies)
    if adapter is not None and bodies:
        bodies.pop("exact", None)           # written by earlier versions
        adapter.load_state(bodies)
    simulation.coupling.load_state(checkpoint.coupling)
    simulation.restore_pair_list(checkpoint.pair_list)
    simulation.restore_ghost_list(checkpoint.ghost_list)
    for observer, state in zip(observers, checkpoint.observer_states):
        observer.restore_state(state)
