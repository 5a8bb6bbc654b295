"""Scenes: what a scenario script or a validation case hands the runner.

A scenario (scenarios/NAME.py, a user's own file, or any module registered
under the entry-point group `fsi.scenarios`) is a function from a frozen,
unit-labelled config to a Scene: the case (particles, bodies, structures),
how long to run, the instruments to sample and how to reduce a run to its
headline numbers. A validation case is a Scene too, with a recorder (its
time series) and a judge (its metrics against data). `fsi.run.runner`
runs either into a directory:

    RUN_DIR/NAME.h5      particles, bodies, instrument series (fsi.run.io)
    RUN_DIR/NAME.xdmf    the frames for ParaView
    RUN_DIR/summary.json headline numbers, status, particles, steps, wall time
    (and whatever tables the scenario writes, e.g. car_park's stability.csv)
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from fsi.build.case import Case
from fsi.config import ConfigError, GuardLimits
from fsi.run.measurements import Measurement, Recorder
from fsi.system import RunSummary


@dataclass
class RunRecord:
    """What a finished run hands to a scene's summary and judge: the case,
    the run summary, every instrument's series and the body series (the same
    arrays as in the HDF5 file), the recorder (None where the scene has none)
    and the run directory for extra tables (None for a run kept in memory)."""

    case: Case
    summary: RunSummary
    series: dict[str, dict[str, np.ndarray]]
    bodies: dict[str, np.ndarray]
    run_dir: Path | None
    recorder: Recorder | None = None


@dataclass(frozen=True)
class Verdict:
    """A judged run: each metric, what it is judged against, and whether the run passed."""

    metrics: dict
    reference: dict
    passed: bool


@dataclass
class Scene:
    name: str
    case: Case
    config: object                           # the frozen config the scene was built from
    end_time_s: float
    output_interval_s: float | None          # particle frames [s]; None writes none
    sample_interval_s: float                 # instrument series [s]
    measurements: list[Measurement] = field(default_factory=list)
    #: extra headline numbers (and tables written into run_dir) from a finished run
    summarise: Callable[[RunRecord], dict] | None = None
    seed: int | None = None
    #: violent scenes tolerate, as DualSPHysics does, a few stray particles
    #: leaving the density band: they are excluded and counted (summary.json)
    guards: GuardLimits = field(default_factory=lambda: GuardLimits(excluded_fluid_fraction=0.05))
    #: a time series sampled on its own interval, written to the HDF5 file as
    #: the series NAME at the end (validation cases)
    recorder: Recorder | None = None
    #: the run's metrics against data (validation cases); None: not judged
    judge: Callable[[RunRecord], Verdict] | None = None


@dataclass(frozen=True)
class ScenarioEntry:
    """A scenario module's registration: its name, a line of description, its
    config type (a frozen dataclass with particle_spacing_m and end_time_s,
    and dim where it offers 2D and 3D) and the function building the scene.
    source: how the command line found it (a registered name, a file path
    or MODULE:ATTRIBUTE), kept in checkpoints and ensembles so that a
    restart or a member finds the same scene."""

    name: str
    description: str
    config_type: type
    build: Callable[[object], Scene]
    dims: tuple[int, ...] = (2,)
    source: str = ""


def config_from_json(config_type: type, values: dict):
    """A scenario config back from the JSON of a run file or checkpoint."""
    default = config_type()
    changes = {}
    for f in dataclasses.fields(default):
        if f.name in values:
            value = values[f.name]
            changes[f.name] = tuple(value) if isinstance(getattr(default, f.name), tuple) else value
    return dataclasses.replace(default, **changes)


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
