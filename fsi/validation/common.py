"""Shared pieces of the validation cases: reference data, the result record,
and the run loop that records time series."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import numpy as np

from fsi.build.case import Case
from fsi.run.checkpoint import Checkpointer, restore
from fsi.config import RunControl, SPHParameters
from fsi.system import RunSummary, Simulation


def case_parameters(scheme: dict, **case_values) -> SPHParameters:
    """A case's SPHParameters: its own values, overridden by the scheme
    options it was given (fsi validate --kernel, --alpha, ...)."""
    return SPHParameters(**{**case_values, **scheme})


def reference_table(filename: str) -> tuple[list[str], np.ndarray]:
    """Column names and data of a CSV in fsi/validation/data (copied, with
    their source headers, from the project's experimental data set)."""
    text = files("fsi.validation").joinpath("data", filename).read_text()
    lines = [line for line in text.splitlines() if line and not line.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return names, data


@dataclass
class ValidationResult:
    case: str
    dp: float
    dim: int
    particles: int
    steps: int
    sim_time: float
    wall_s: float
    metrics: dict
    reference: dict
    passed: bool
    status: str = "completed"
    notes: dict = field(default_factory=dict)

    def to_json(self) -> str:
        def clean(value):
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, (np.floating, np.integer)):
                return value.item()
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            if isinstance(value, (list, tuple)):
                return [clean(v) for v in value]
            return value
        return json.dumps(clean(self.__dict__))


class Recorder:
    """Observer that samples `measure(simulation) -> dict` every `interval_s`
    of simulated time (and at t = 0)."""

    def __init__(self, measure, interval_s: float):
        self.measure = measure
        self.interval_s = interval_s
        self.rows: list[dict] = []
        self._next = 0.0

    def __call__(self, simulation: Simulation) -> None:
        if simulation.time_s >= self._next - 1e-12:
            row = {"time_s": simulation.time_s}
            row.update(self.measure(simulation))
            self.rows.append(row)
            self._next += self.interval_s

    def checkpoint_state(self) -> dict:
        return {"rows": self.rows, "next": self._next}

    def restore_state(self, state: dict) -> None:
        self.rows, self._next = state["rows"], state["next"]

    def column(self, name: str) -> np.ndarray:
        return np.array([row[name] for row in self.rows])


class ValidationCase:
    """One case: how to build it, how long to run, what to record and how to judge it."""

    name = ""
    dim = 2
    #: the dimensions it can run in: a 3D case that is an extrusion of a 2D
    #: section lists 2 as well, and in_dimension(2) gives that section
    dims: tuple[int, ...] = ()
    description = ""
    #: why `fsi run` refuses the case, where it is more than one run (a
    #: comparison of runs): one line naming what to use instead; empty where
    #: the case is one run
    not_one_run = ""
    #: whether the case measures error against data (metrics ending in
    #: _error, which fsi advise targets); a comparison of runs with each
    #: other has none
    has_error_metrics = True

    def in_dimension(self, dim: int) -> "ValidationCase":
        raise NotImplementedError

    def default_dp(self) -> float:
        raise NotImplementedError

    def build(self, dp: float) -> Case:
        raise NotImplementedError

    def end_time_s(self) -> float:
        raise NotImplementedError

    def recorder(self, case: Case) -> Recorder:
        raise NotImplementedError

    def judge(self, case: Case, recorder: Recorder, summary: RunSummary) -> tuple[dict, dict, bool]:
        """(metrics, reference, passed)."""
        raise NotImplementedError

    def plot(self, case: Case, recorder: Recorder, path: Path) -> None:
        raise NotImplementedError

    def run(self, dp: float | None = None, end_time_s: float | None = None, writer=None,
            output_interval_s: float | None = None, progress: bool = False,
            plot_path: Path | None = None, case: Case | None = None,
            adapter: str | None = None, checkpoints=None, run_dir: Path | None = None,
            run_identity: dict | None = None, restart=None) -> ValidationResult:
        """Build (or take the given `case`), run, record and judge; `adapter`
        names the rigid-body backend for cases with bodies (default builtin).
        checkpoints (a CheckpointPolicy), with run_dir and run_identity (what
        a restart rebuilds from), writes checkpoints; restart continues from one."""
        if case is None:
            case = self.build(dp if dp is not None else self.default_dp())
        dp = case.parameters.particle_spacing_m
        # at the start: leaving fluid is removed
        particles = case.state.count if restart is None else restart.run["particles"]
        fluid_at_start = {"fluid_mass_kg": case.fluid_mass_kg, "fluid_volume_m3": case.fluid_volume_m3}
        simulation = Simulation(case, adapter=adapter if case.bodies else None)
        recorder = self.recorder(case)
        if restart is None:
            recorder(simulation)
        else:
            restore(simulation, restart, observers=[recorder])
        checkpointer = None
        if checkpoints is not None and run_dir is not None:
            checkpointer = Checkpointer(run_dir, checkpoints, run_identity or {}, observers=[recorder])
        control = RunControl(end_time_s=end_time_s or self.end_time_s(),
                             output_interval_s=output_interval_s, progress_bar=progress)
        summary = simulation.run(control, observers=[recorder], writer=writer, checkpointer=checkpointer)
        if writer is not None:
            writer.write_series(self.name, {k: recorder.column(k) for k in recorder.rows[0]})
            writer.close(summary)
        metrics, reference, passed = self.judge(case, recorder, summary)
        if plot_path is not None:
            self.plot(case, recorder, Path(plot_path))
        return ValidationResult(
            case=self.name, dp=dp, dim=case.parameters.dim, particles=particles,
            steps=summary.steps, sim_time=summary.sim_time_s, wall_s=summary.wall_s,
            metrics=metrics, reference=reference,
            passed=bool(passed and summary.status == "completed"),
            status=summary.status if summary.blow_up is None else f"blow-up: {summary.blow_up}",
            notes={"removed_fluid": summary.removed_fluid, "leaked_fluid": summary.leaked_fluid, **fluid_at_start,
                   "timings_s": simulation.timings.as_dict()})


def mean_relative_error(simulated: np.ndarray, expected: np.ndarray) -> float:
    return float(np.mean(np.abs(simulated - expected) / np.abs(expected)))


def swing_turns(t: np.ndarray, y: np.ndarray, least_swing: float) -> list[tuple[float, float, int]]:
    """The crests (+1) and troughs (-1) of an oscillation, as (time, value,
    kind), alternating: a turn counts once the series has come back from it
    by least_swing, so that noise smaller than that makes none. The series'
    first point is never a turn."""
    first = next((i for i in range(1, len(y)) if abs(y[i] - y[0]) >= least_swing), None)
    if first is None:
        return []
    direction = 1 if y[first] > y[0] else -1      # +1: heading for a crest
    candidate = first
    turns = []
    for i in range(first + 1, len(y)):
        if (y[i] - y[candidate]) * direction >= 0:
            candidate = i
        elif (y[candidate] - y[i]) * direction >= least_swing:
            turns.append((float(t[candidate]), float(y[candidate]), direction))
            direction = -direction
            candidate = i
    return turns


def swing_period(turns: list[tuple[float, float, int]]) -> float:
    """The mean spacing of successive crests and of successive troughs
    (nan with fewer than three turns)."""
    spacings = [later[0] - earlier[0] for earlier, later in zip(turns, turns[2:])]
    return float(np.mean(spacings)) if spacings else float("nan")
