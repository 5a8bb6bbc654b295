"""Shared pieces of the validation cases: reference data, the case as a
scene with a recorder and a judge, and the series arithmetic of judges."""
from __future__ import annotations

import math
from importlib.resources import files
from pathlib import Path

import numpy as np

from fsi.build.case import Case
from fsi.config import GuardLimits, SPHParameters
from fsi.run.measurements import Recorder
from fsi.run.runner import RunResult, run_scene
from fsi.run.scene import RunRecord, Scene, Verdict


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


class ValidationCase:
    """One case: how to build it, how long to run, what to record and how to
    judge it. `scene()` makes it a Scene with a recorder and a judge, which
    the one runner (fsi.run.runner) runs like any other."""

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
    #: why its data cannot judge the solver, where its set-up is incomplete or
    #: second-hand (one line): the case keeps its metrics and `passed`, and
    #: `fsi list`, the README and docs/validation.md mark it "reported: the
    #: data's set-up is incomplete" so that no reader takes it for acceptance;
    #: empty for a case that is an acceptance test
    reported_only = ""
    #: the names of the runs a case is made of, where `run(parts=...)` (fsi
    #: validate --part) can run some of them; empty for a case of one run
    parts: tuple[str, ...] = ()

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

    def judge(self, record: RunRecord) -> Verdict:
        raise NotImplementedError

    def plot(self, case: Case, recorder: Recorder, path: Path) -> None:
        raise NotImplementedError

    def scene(self, dp: float | None = None, end_time_s: float | None = None,
              output_interval_s: float | None = None) -> Scene:
        """The case as a Scene: built at dp (default: the case's), run to
        end_time_s (the case's), its recorder sampled and its judge called
        on the finished run. Validation cases run with the default guards:
        a fluid particle leaving the density band stops the run."""
        case = self.build(dp if dp is not None else self.default_dp())
        return Scene(name=self.name, case=case, config=getattr(self, "config", None),
                     end_time_s=end_time_s or self.end_time_s(), output_interval_s=output_interval_s,
                     sample_interval_s=math.inf, guards=GuardLimits(), recorder=self.recorder(case),
                     judge=self.judge)

    def run(self, dp: float | None = None, end_time_s: float | None = None, progress: bool = False,
            plot_path: Path | None = None, adapter: str | None = None) -> RunResult:
        """Build, run in memory, record and judge; `adapter` names the
        rigid-body backend for cases with bodies (default builtin);
        plot_path: a PNG of the run against the data."""
        scene = self.scene(dp, end_time_s)
        result = run_scene(scene, adapter=adapter, progress=progress)
        if plot_path is not None:
            self.plot(scene.case, scene.recorder, Path(plot_path))
        return result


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


class PartRun(ValidationCase):
    """One run of a case that is several (a density, a release, a wave
    period), run with the common loop: the parent gives how to build it,
    its end time, its recorder and its judge; the recorder of the last run
    stays as `last_recorder` for the parent's combined judge and plot."""

    def __init__(self, name: str, dim: int, build, end_time_s: float, make_recorder, judge):
        self.name = name
        self.dim = dim
        self._build = build
        self._end_time_s = end_time_s
        self._make_recorder = make_recorder
        self._judge = judge
        self.last_recorder = None

    def build(self, dp: float) -> Case:
        return self._build(dp)

    def end_time_s(self) -> float:
        return self._end_time_s

    def recorder(self, case: Case) -> Recorder:
        self.last_recorder = self._make_recorder(case)
        return self.last_recorder

    def judge(self, record: RunRecord) -> Verdict:
        return self._judge(record)


def combined_result(name: str, results: list[RunResult], dp: float, dim: int, metrics: dict, reference: dict,
                    passed: bool, notes: dict | None = None) -> RunResult:
    """One RunResult for a case made of several runs: counts summed, the
    largest run's particles and the longest simulated time; passed only
    where every run completed too."""
    status = "; ".join(sorted({r.status for r in results}))
    return RunResult(
        name=name, status=status, particles=max(r.particles for r in results), steps=sum(r.steps for r in results),
        sim_time_s=max(r.sim_time_s for r in results), wall_s=sum(r.wall_s for r in results), dp=dp, dim=dim,
        removed_fluid=sum(r.removed_fluid for r in results), excluded_fluid=sum(r.excluded_fluid for r in results),
        leaked_fluid=sum(r.leaked_fluid for r in results), metrics=metrics, reference=reference,
        passed=bool(passed) and all(r.status == "completed" for r in results), notes=notes or {})
