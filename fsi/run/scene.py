"""Scenes: what a scenario script returns, and how one is run.

A scenario (scenarios/NAME.py, installed as fsi.scenarios.NAME) is a function
from a frozen, unit-labelled config to a Scene: the case (particles, bodies,
structures), how long to run, the instruments to sample and how to reduce a
run to its headline numbers. `run_scene` runs it into a directory:

    RUN_DIR/NAME.h5      particles, bodies, instrument series (fsi.run.io)
    RUN_DIR/NAME.xdmf    the frames for ParaView
    RUN_DIR/summary.json headline numbers, status, particles, steps, wall time
    (and whatever tables the scenario writes, e.g. car_park's stability.csv)
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from fsi.build.case import Case
from fsi.config import ConfigError, GuardLimits, RunControl
from fsi.run.checkpoint import Checkpoint, CheckpointPolicy, Checkpointer, restore
from fsi.run.io import RunWriter, _jsonable, parameters_json, write_text_atomic
from fsi.run.measurements import Measurement
from fsi.sph.neighbors import CellList
from fsi.system import RunSummary, Simulation


@dataclass
class RunRecord:
    """What a finished run hands to a scenario's summary: the case, the run
    summary, every instrument's series and the body series (the same arrays
    as in the HDF5 file), and the run directory for extra tables."""

    case: Case
    summary: RunSummary
    series: dict[str, dict[str, np.ndarray]]
    bodies: dict[str, np.ndarray]
    run_dir: Path


@dataclass
class Scene:
    name: str
    case: Case
    config: object                           # the frozen config the scene was built from
    end_time_s: float
    output_interval_s: float                 # particle frames [s]
    sample_interval_s: float                 # instrument series [s]
    measurements: list[Measurement] = field(default_factory=list)
    #: extra headline numbers (and tables written into run_dir) from a finished run
    summarise: Callable[[RunRecord], dict] | None = None
    seed: int | None = None
    #: violent scenes tolerate, as DualSPHysics does, a few stray particles
    #: leaving the density band: they are excluded and counted (summary.json)
    guards: GuardLimits = field(default_factory=lambda: GuardLimits(excluded_fluid_fraction=0.05))


@dataclass(frozen=True)
class ScenarioEntry:
    """A scenario module's registration: its name, a line of description, its
    config type (a frozen dataclass with particle_spacing_m and end_time_s,
    and dim where it offers 2D and 3D) and the function building the scene."""

    name: str
    description: str
    config_type: type
    build: Callable[[object], Scene]
    dims: tuple[int, ...] = (2,)


class _Sampler:
    """Observer: body rows every step, instrument rows every sample interval."""

    def __init__(self, scene: Scene, writer: RunWriter | None):
        self.scene = scene
        self.writer = writer
        self.series: dict[str, dict[str, list]] = {m.name: {} for m in scene.measurements}
        self.bodies: dict[str, list] = {}
        self._next = 0.0
        self._last_sample_s: float | None = None

    def __call__(self, simulation: Simulation) -> None:
        if simulation.coupling.body_count:
            row = _body_row(simulation)
            for key, value in row.items():
                self.bodies.setdefault(key, []).append(value)
            if self.writer is not None:
                self.writer.append_series("/bodies", row)
        if simulation.time_s < self._next - 1e-12 or not self.scene.measurements:
            return
        self._next += self.scene.sample_interval_s
        self.sample(simulation)

    def finish(self, simulation: Simulation) -> None:
        """The instruments at the run's last state too, so that every series ends where the run ended."""
        if self.scene.measurements and self._last_sample_s != simulation.time_s:
            self.sample(simulation)

    def sample(self, simulation: Simulation) -> None:
        self._last_sample_s = simulation.time_s
        cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m)
        for measurement in self.scene.measurements:
            row = {"time_s": simulation.time_s}
            row.update(measurement.sample(simulation, cells))
            for key, value in row.items():
                self.series[measurement.name].setdefault(key, []).append(np.asarray(value, dtype=float))
            if self.writer is not None:
                self.writer.append_series(measurement.name, row)

    def checkpoint_state(self) -> dict:
        return {"series": self.series, "bodies": self.bodies, "next": self._next, "last": self._last_sample_s}

    def restore_state(self, state: dict) -> None:
        self.series, self.bodies = state["series"], state["bodies"]
        self._next, self._last_sample_s = state["next"], state["last"]

    def stacked(self):
        series = {name: {k: np.stack(v) for k, v in columns.items()} for name, columns in self.series.items()
                  if columns}
        bodies = {k: np.stack([np.asarray(x, dtype=float) for x in v]) for k, v in self.bodies.items()}
        return series, bodies


def _body_row(simulation: Simulation) -> dict:
    coupling = simulation.coupling
    states = coupling.body_states()
    return {"time_s": simulation.time_s,
            "position_m": np.array([b.position_m for b in states]),
            "orientation_wxyz": np.array([b.orientation_wxyz for b in states]),
            "linear_velocity_m_s": np.array([b.linear_velocity_m_s for b in states]),
            "angular_velocity_rad_s": np.array([b.angular_velocity_rad_s for b in states]),
            "fluid_force_n": coupling.last_forces.copy(), "fluid_torque_nm": coupling.last_torques.copy(),
            "contact_force_n": coupling.last_contact_forces.copy(),
            "contact_torque_nm": coupling.last_contact_torques.copy()}


@dataclass
class SceneResult:
    name: str
    status: str
    particles: int
    steps: int
    sim_time_s: float
    wall_s: float
    headline: dict
    run_dir: Path
    removed_fluid: int = 0
    excluded_fluid: int = 0
    leaked_fluid: int = 0
    #: [kg; kg/m in 2D] and [m^3; m^2 in 2D] the water the fluid particles stood for at t = 0
    fluid_mass_kg: float = float("nan")
    fluid_volume_m3: float = float("nan")
    #: wall-clock seconds by phase of the step (fsi.system.StepTimings); the
    #: rest of wall_s is the instruments and the loop itself
    timings_s: dict = field(default_factory=dict)

    def phase_shares(self) -> dict[str, float]:
        """Each phase's share of the run's wall time, 'other' the remainder."""
        if not self.wall_s > 0:
            return {}
        shares = {name: seconds / self.wall_s for name, seconds in self.timings_s.items()}
        shares["other"] = max(0.0, 1.0 - sum(shares.values()))
        return shares

    def as_dict(self) -> dict:
        def clean(value):
            value = _jsonable(value)
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            if isinstance(value, list):
                return [clean(v) for v in value]
            return value
        return clean({"scenario": self.name, "status": self.status, "particles": self.particles,
                      "steps": self.steps, "sim_time_s": self.sim_time_s, "wall_s": self.wall_s,
                      "removed_fluid": self.removed_fluid, "excluded_fluid": self.excluded_fluid,
                      "leaked_fluid": self.leaked_fluid, "fluid_mass_kg": self.fluid_mass_kg,
                      "fluid_volume_m3": self.fluid_volume_m3, "timings_s": self.timings_s,
                      "phase_shares": self.phase_shares(),
                      "headline": self.headline, "run_dir": str(self.run_dir)})


def writable_directory(run_dir: str | Path) -> Path:
    """run_dir, created, after a test that a file can be written in it."""
    run_dir = Path(run_dir)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / ".fsi-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise ConfigError(f"output directory {str(run_dir)!r} cannot be written: {error.strerror or error}") from None
    return run_dir


def config_from_json(config_type: type, values: dict):
    """A scenario config back from the JSON of a run file or checkpoint."""
    default = config_type()
    changes = {}
    for f in dataclasses.fields(default):
        if f.name in values:
            value = values[f.name]
            changes[f.name] = tuple(value) if isinstance(getattr(default, f.name), tuple) else value
    return dataclasses.replace(default, **changes)


def run_scene(scene: Scene, run_dir: str | Path, adapter: str | None = None, progress: bool = False,
              end_time_s: float | None = None, checkpoints: CheckpointPolicy | None = CheckpointPolicy(),
              restart: Checkpoint | None = None) -> SceneResult:
    """Run a scene into run_dir (created); the HDF5 file is closed, with its
    status, whatever happens, and summary.json is written at the end.
    checkpoints: when to write RUN_DIR/checkpoint.h5 (None: never);
    restart: a checkpoint of this scene to continue from (fsi.run.checkpoint)."""
    run_dir = writable_directory(run_dir)
    end = end_time_s if end_time_s is not None else scene.end_time_s
    case = scene.case
    fluid_at_start = case.fluid_mass_kg, case.fluid_volume_m3      # as built: a restart rebuilds the same case
    simulation = Simulation(case, guards=scene.guards, adapter=adapter if case.bodies else None)
    h5_path = run_dir / f"{scene.name}.h5"
    if restart is None:
        particles = case.state.count
        writer = RunWriter(h5_path, case, config=scene.config, seed=scene.seed)
    else:
        particles = restart.run["particles"]
        writer = RunWriter.resume(h5_path, case, restart.time_s)
    sampler = _Sampler(scene, writer)
    summary = None
    try:
        checkpointer = None
        if checkpoints is not None:
            identity = {"kind": "scenario", "name": scene.name, "config": json.loads(parameters_json(scene.config)),
                        "adapter": adapter, "output_interval_s": scene.output_interval_s, "particles": particles}
            checkpointer = Checkpointer(run_dir, checkpoints, identity, observers=[sampler])
        if restart is None:
            sampler(simulation)
        else:
            restore(simulation, restart, observers=[sampler])
        control = RunControl(end_time_s=end, output_interval_s=min(scene.output_interval_s, end),
                             progress_bar=progress)
        summary = simulation.run(control, observers=[sampler], writer=writer, checkpointer=checkpointer)
        sampler.finish(simulation)
        if simulation.excluded_log:
            log = simulation.excluded_log
            writer.write_series("excluded_fluid", {
                "time_s": np.concatenate([np.full(len(e["identity"]), e["time_s"]) for e in log]),
                "identity": np.concatenate([e["identity"] for e in log]),
                "position_m": np.concatenate([e["position_m"] for e in log]),
                "density_kg_m3": np.concatenate([e["density_kg_m3"] for e in log])})
    finally:
        writer.close(summary if summary is not None else RunSummary(
            simulation.step_count, simulation.time_s, 0.0, simulation.removed_fluid, "interrupted"))
    series, bodies = sampler.stacked()
    headline = {}
    for measurement in scene.measurements:
        if measurement.name in series:
            headline.update(measurement.headline(series[measurement.name]))
    if scene.summarise is not None:
        headline.update(scene.summarise(RunRecord(case, summary, series, bodies, run_dir)))
    status = summary.status if summary.blow_up is None else f"blow-up: {summary.blow_up}"
    result = SceneResult(scene.name, status, particles, summary.steps, summary.sim_time_s, summary.wall_s,
                         headline, run_dir, summary.removed_fluid, summary.excluded_fluid, summary.leaked_fluid,
                         *fluid_at_start, simulation.timings.as_dict())
    # whole or absent, never half written: an ensemble trusts a summary that parses
    write_text_atomic(run_dir / "summary.json", json.dumps(result.as_dict(), indent=2) + "\n")
    return result


def print_summary(result: SceneResult, stream=None) -> None:
    # sys.stdout looked up at the call, not bound at import (a replaced stdout would be closed)
    stream = stream if stream is not None else sys.stdout
    print(f"{result.name}: {result.particles} particles, {result.steps} steps to t = {result.sim_time_s:.4g} s "
          f"in {result.wall_s:.1f} s; {result.status}; fluid particles left the domain: {result.removed_fluid}, "
          f"excluded for density: {result.excluded_fluid}, found inside a wall: {result.leaked_fluid}", file=stream)
    shares = result.phase_shares()
    if shares:
        print("  wall time by phase: " + ", ".join(f"{name.replace('_', ' ')} {share:.0%}"
                                                   for name, share in shares.items()), file=stream)
    scalars = {k: v for k, v in result.headline.items() if not isinstance(v, (list, dict))}
    width = max((len(k) for k in scalars), default=0) + 2
    for key, value in scalars.items():
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"  {key:<{width}}{shown}", file=stream)
    print(f"  output: {result.run_dir}", file=stream)


# -- the scenario registry -----------------------------------------------------
def scenario_entries() -> dict[str, ScenarioEntry]:
    """Every module of fsi.scenarios (the scenarios/ folder) with a SCENARIO entry."""
    import importlib
    import pkgutil

    import fsi.scenarios as package
    entries = {}
    for module in pkgutil.iter_modules(package.__path__):
        if module.name.startswith("_"):
            continue
        entry = getattr(importlib.import_module(f"fsi.scenarios.{module.name}"), "SCENARIO", None)
        if entry is not None:
            entries[entry.name] = entry
    return entries


def get_scenario(name: str) -> ScenarioEntry:
    entries = scenario_entries()
    if name not in entries:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(sorted(entries))}")
    return entries[name]


def check_setting_names(scenario: str, config_type: type, names) -> None:
    """A ConfigError naming any of `names` that the scenario's config lacks."""
    settings = {f.name for f in dataclasses.fields(config_type)}
    unknown = sorted(set(names) - settings)
    if unknown:
        raise ConfigError(f"scenario {scenario!r} has no setting {', '.join(unknown)}; "
                          f"its settings: {', '.join(sorted(settings))}")


def configure(entry: ScenarioEntry, dp: float | None = None, end_time_s: float | None = None,
              dim: int | None = None, base=None, **changes):
    """The scenario's config (its default, or `base`) with the command
    line's changes, each checked: a positive dp and end time, a dimension the
    scenario offers, settings the config has."""
    config = base if base is not None else entry.config_type()
    if dp is not None:
        if not dp > 0:
            raise ConfigError(f"--dp must be positive, got {dp}")
        changes["particle_spacing_m"] = dp
    if end_time_s is not None:
        if not end_time_s > 0:
            raise ConfigError(f"--t-end must be positive, got {end_time_s}")
        changes["end_time_s"] = end_time_s
    if dim is not None:
        if dim not in entry.dims:
            raise ConfigError(f"scenario {entry.name!r} runs in {' or '.join(f'{d}D' for d in entry.dims)}, "
                              f"not {dim}D")
        if len(entry.dims) > 1:
            changes["dim"] = dim
    check_setting_names(entry.name, entry.config_type, changes)
    return dataclasses.replace(config, **changes)


def script_main(entry: ScenarioEntry, argv=None) -> int:
    """`python scenarios/NAME.py [fsi run options]`: the same as `fsi run NAME`."""
    from fsi.cli import main
    return main(["run", entry.name, *(sys.argv[1:] if argv is None else argv)])
