"""The one runner: a Scene (a scenario's, a user's, or a validation case's)
run to its result, in memory or into a run directory, from the start or
from a checkpoint. `fsi run` and `fsi validate` both come here.

    run_scene(scene, run_dir=None)      in memory: the result only
    run_scene(scene, run_dir)           RUN_DIR/NAME.h5, NAME.xdmf, summary.json, checkpoint.h5
    run_scene(scene, run_dir, restart=fsi.run.checkpoint.load(run_dir))
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fsi.config import ConfigError, RunControl
from fsi.run.boundary_flow import OpenBoundaryFlow
from fsi.run.checkpoint import Checkpoint, CheckpointPolicy, Checkpointer, restore
from fsi.run.io import RunWriter, json_text, jsonable, write_text_atomic
from fsi.run.scene import RunRecord, Scene
from fsi.sph.neighbors import CellList
from fsi.system import RunSummary, Simulation


class _Sampler:
    """Observer: body rows every step, instrument rows every sample interval."""

    def __init__(self, scene: Scene, writer: RunWriter | None, measurements: list):
        self.scene = scene
        self.writer = writer
        self.measurements = measurements          # the scene's, and the runner's own (open boundaries)
        self.series: dict[str, dict[str, list]] = {m.name: {} for m in measurements}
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
        if simulation.time_s < self._next - 1e-12 or not self.measurements:
            return
        self._next += self.scene.sample_interval_s
        self.sample(simulation)

    def finish(self, simulation: Simulation) -> None:
        """The instruments at the run's last state too, so that every series ends where the run ended."""
        if self.measurements and self._last_sample_s != simulation.time_s:
            self.sample(simulation)

    def sample(self, simulation: Simulation) -> None:
        self._last_sample_s = simulation.time_s
        cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m) \
            if self.scene.measurements else None
        for measurement in self.measurements:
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
    """The bodies' row of this step, from the states and wrenches the
    coupling read and applied in it (read once a step: fsi.bodies.coupling)."""
    coupling = simulation.coupling
    states = coupling.states
    row = {"time_s": simulation.time_s,
           "position_m": np.array([b.position_m for b in states]),
           "orientation_wxyz": np.array([b.orientation_wxyz for b in states]),
           "linear_velocity_m_s": np.array([b.linear_velocity_m_s for b in states]),
           "angular_velocity_rad_s": np.array([b.angular_velocity_rad_s for b in states]),
           "fluid_force_n": coupling.last_forces.copy(), "fluid_torque_nm": coupling.last_torques.copy(),
           "contact_force_n": coupling.last_contact_forces.copy(),
           "contact_torque_nm": coupling.last_contact_torques.copy()}
    if coupling.rigged:
        row["rig_force_n"] = coupling.last_rig_forces.copy()
    return row


@dataclass
class RunResult:
    """What a run gives back, and what summary.json and `--json` hold.
    metrics, reference and passed are those of the scene's judge (None
    where the scene is not judged); headline the instruments' and the
    scene's own numbers."""

    name: str
    status: str
    particles: int
    steps: int
    sim_time_s: float
    wall_s: float
    dp: float
    dim: int
    headline: dict = field(default_factory=dict)
    run_dir: Path | None = None
    removed_fluid: int = 0
    excluded_fluid: int = 0
    leaked_fluid: int = 0
    #: [kg; kg/m in 2D] and [m^3; m^2 in 2D] the water the fluid particles stood for at t = 0
    fluid_mass_kg: float = float("nan")
    fluid_volume_m3: float = float("nan")
    #: wall-clock seconds by phase of the step (fsi.system.StepTimings); the
    #: rest of wall_s is the instruments and the loop itself
    timings_s: dict = field(default_factory=dict)
    metrics: dict | None = None
    reference: dict | None = None
    passed: bool | None = None
    #: what a result that combines several runs keeps of each (validation cases that are not one run)
    notes: dict = field(default_factory=dict)
    #: a case with inlets or outlets: mass in and out and the balance (fsi.run.boundary_flow); None where closed
    open_boundaries: dict | None = None

    def phase_shares(self) -> dict[str, float]:
        """Each phase's share of the run's wall time, 'other' the remainder."""
        if not self.wall_s > 0:
            return {}
        shares = {name: seconds / self.wall_s for name, seconds in self.timings_s.items()}
        shares["other"] = max(0.0, 1.0 - sum(shares.values()))
        return shares

    def as_dict(self) -> dict:
        values = {"name": self.name, "status": self.status, "particles": self.particles, "steps": self.steps,
                  "sim_time_s": self.sim_time_s, "wall_s": self.wall_s, "dp": self.dp, "dim": self.dim,
                  "removed_fluid": self.removed_fluid, "excluded_fluid": self.excluded_fluid,
                  "leaked_fluid": self.leaked_fluid, "fluid_mass_kg": self.fluid_mass_kg,
                  "fluid_volume_m3": self.fluid_volume_m3, "timings_s": self.timings_s,
                  "phase_shares": self.phase_shares(), "headline": self.headline,
                  "run_dir": None if self.run_dir is None else str(self.run_dir)}
        if self.passed is not None:
            values.update(metrics=self.metrics, reference=self.reference, passed=self.passed)
        if self.notes:
            values["notes"] = self.notes
        if self.open_boundaries is not None:
            values["open_boundaries"] = self.open_boundaries
        return jsonable(values)

    def to_json(self, indent: int | None = None) -> str:
        return json_text(self.as_dict(), indent=indent)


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


def scenario_recipe(scene: Scene, source: str) -> dict:
    """What a restart rebuilds a scenario's scene from: where to find it and its config."""
    return {"kind": "scenario", "source": source, "config": jsonable(scene.config)}


def run_scene(scene: Scene, run_dir: str | Path | None = None, adapter: str | None = None, progress: bool = False,
              end_time_s: float | None = None, checkpoints: CheckpointPolicy | None = CheckpointPolicy(),
              restart: Checkpoint | None = None, recipe: dict | None = None, device: str = "cpu") -> RunResult:
    """Run a scene. run_dir None: in memory, nothing written. Otherwise into
    run_dir (created): the HDF5 file is closed, with its status, whatever
    happens, and summary.json is written at the end; checkpoints: when to
    write RUN_DIR/checkpoint.h5 (None: never); restart: a checkpoint of this
    scene to continue from; recipe: what a restart rebuilds the scene from
    (kept in the checkpoint; default: the scene's config, found by its name).
    device: "cpu" or "gpu" (fsi.sph.gpu; its runs write no checkpoints yet
    and do not continue one)."""
    if device == "gpu":
        if restart is not None:
            raise ConfigError("a run on the GPU does not continue from a checkpoint yet: restart it with "
                              "--device cpu")
        checkpoints = None
    run_dir = writable_directory(run_dir) if run_dir is not None else None
    end = end_time_s if end_time_s is not None else scene.end_time_s
    case = scene.case
    fluid_at_start = case.fluid_mass_kg, case.fluid_volume_m3      # as built: a restart rebuilds the same case
    simulation = Simulation(case, guards=scene.guards, adapter=adapter if case.bodies else None, device=device)
    particles = case.state.count if restart is None else restart.run["particles"]
    writer = None
    if run_dir is not None:
        h5_path = run_dir / f"{scene.name}.h5"
        writer = (RunWriter(h5_path, case, config=scene.config, seed=scene.seed) if restart is None
                  else RunWriter.resume(h5_path, case, restart.time_s))
    own = [OpenBoundaryFlow(simulation)] if simulation.open_boundaries is not None else []
    sampler = _Sampler(scene, writer, list(scene.measurements) + own)
    observers = [sampler] + ([scene.recorder] if scene.recorder is not None else [])
    summary = None
    try:
        checkpointer = None
        if checkpoints is not None and run_dir is not None:
            identity = {"name": scene.name, "adapter": adapter, "output_interval_s": scene.output_interval_s,
                        "particles": particles, **(recipe or scenario_recipe(scene, scene.name))}
            checkpointer = Checkpointer(run_dir, checkpoints, identity, observers=observers)
        if restart is None:
            for observer in observers:
                observer(simulation)
        else:
            restore(simulation, restart, observers=observers)
        interval = scene.output_interval_s
        control = RunControl(end_time_s=end, output_interval_s=None if interval is None else min(interval, end),
                             progress_bar=progress)
        summary = simulation.run(control, observers=observers, writer=writer, checkpointer=checkpointer)
        sampler.finish(simulation)
        if writer is not None:
            _write_excluded_fluid(writer, simulation.excluded_log)
            if scene.recorder is not None and scene.recorder.rows:
                writer.write_series(scene.name, scene.recorder.columns())
    finally:
        if writer is not None:
            writer.close(summary if summary is not None else RunSummary(
                simulation.step_count, simulation.time_s, 0.0, simulation.removed_fluid, "interrupted"))
    series, bodies = sampler.stacked()
    record = RunRecord(case, summary, series, bodies, run_dir, scene.recorder)
    headline = {}
    for measurement in scene.measurements:
        if measurement.name in series:
            headline.update(measurement.headline(series[measurement.name]))
    boundary_flow = own[0].headline(series[own[0].name]) if own and own[0].name in series else None
    if scene.summarise is not None:
        headline.update(scene.summarise(record))
    status = summary.status if summary.blow_up is None else f"blow-up: {summary.blow_up}"
    result = RunResult(scene.name, status, particles, summary.steps, summary.sim_time_s, summary.wall_s,
                       case.parameters.particle_spacing_m, case.parameters.dim, headline, run_dir,
                       summary.removed_fluid, summary.excluded_fluid, summary.leaked_fluid,
                       *fluid_at_start, simulation.timings.as_dict(), open_boundaries=boundary_flow)
    if scene.judge is not None:
        verdict = scene.judge(record)
        result.metrics, result.reference = verdict.metrics, verdict.reference
        result.passed = bool(verdict.passed and summary.status == "completed")
    if run_dir is not None:
        # whole or absent, never half written: an ensemble trusts a summary that parses
        write_text_atomic(run_dir / "summary.json", result.to_json(indent=2) + "\n")
    return result


def _write_excluded_fluid(writer: RunWriter, log: list[dict]) -> None:
    if not log:
        return
    writer.write_series("excluded_fluid", {
        "time_s": np.concatenate([np.full(len(e["identity"]), e["time_s"]) for e in log]),
        "identity": np.concatenate([e["identity"] for e in log]),
        "position_m": np.concatenate([e["position_m"] for e in log]),
        "density_kg_m3": np.concatenate([e["density_kg_m3"] for e in log])})


def print_summary(result: RunResult, stream=None) -> None:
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
    if result.metrics:
        scalars.update({k: v for k, v in result.metrics.items() if not isinstance(v, (list, dict))})
    width = max((len(k) for k in scalars), default=0) + 2
    for key, value in scalars.items():
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"  {key:<{width}}{shown}", file=stream)
    if result.open_boundaries is not None:
        flow = result.open_boundaries
        print(f"  open boundaries: mass in {flow['mass_in_kg']:.4g} kg, out {flow['mass_out_kg']:.4g} kg, "
              f"fluid {flow['fluid_mass_start_kg']:.4g} -> {flow['fluid_mass_end_kg']:.4g} kg, "
              f"unaccounted {flow['mass_balance_kg']:.3g} kg", file=stream)
    if result.passed is not None:
        print("  passed" if result.passed else "  NOT passed", file=stream)
    if result.run_dir is not None:
        print(f"  output: {result.run_dir}", file=stream)
