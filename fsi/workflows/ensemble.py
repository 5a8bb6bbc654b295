"""Ensembles of scenario runs on Dask's distributed scheduler.

A coastal risk study runs one scenario many times over its config (wave
height, water level, car mass, ...) and looks at the distribution of the
headline numbers. Each member is an ordinary run (`fsi.run.runner.run_scene`)
with its own directory, HDF5 file and summary.json; Dask places the members
on workers: a `LocalCluster` sized to this machine by default, or any
running cluster given by its scheduler address or a `Client`.

    OUT/ensemble.json        the scenario, the settings shared by every member
                             and each member's parameters (what --resume reads)
    OUT/member_NNNN/         one run directory per member (+ member.json)
    OUT/ensemble.csv         members x parameters x headline numbers, rewritten
                             as each member finishes
    OUT/ensemble_NAME.png    a headline number against each parameter, and its
                             exceedance curve

Faults: a member that raises is recorded with its error; a lost worker is
rescheduled by Dask, and a member that still fails for a reason other than
its own parameters (a ConfigError) is submitted once more. `resume` re-runs
only members without a valid summary.json, so nothing finished is recomputed.
"""
from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

from fsi.config import ConfigError
from fsi.run.io import json_text, write_rows_csv, write_text_atomic

MANIFEST = "ensemble.json"
TABLE = "ensemble.csv"
#: submissions of a member whose failure is not its own parameters' fault
ATTEMPTS = 2


@dataclass(frozen=True)
class Member:
    index: int
    parameters: dict               # config field -> value

    @property
    def name(self) -> str:
        return f"member_{self.index:04d}"


# -- the parameter space ---------------------------------------------------------
def parse_parameter(text: str) -> tuple[str, list | tuple[float, float]]:
    """'NAME=v1,v2,...' (values for a grid) or 'NAME=LOW:HIGH' (a range for
    Latin-hypercube sampling)."""
    name, sep, values = text.partition("=")
    name, values = name.strip(), values.strip()
    if not sep or not name or not values:
        raise ConfigError(f"--param {text!r}: write NAME=V1,V2,... or NAME=LOW:HIGH")
    if ":" in values:
        low, _, high = values.partition(":")
        try:
            bounds = (float(low), float(high))
        except ValueError:
            raise ConfigError(f"--param {text!r}: the range LOW:HIGH must be two numbers") from None
        if not (math.isfinite(bounds[0]) and math.isfinite(bounds[1]) and bounds[0] < bounds[1]):
            raise ConfigError(f"--param {text!r}: the range needs finite LOW < HIGH")
        return name, bounds
    return name, [v.strip() for v in values.split(",") if v.strip()]


def _field_types(config_type) -> dict[str, type]:
    default = config_type()
    return {f.name: type(getattr(default, f.name)) for f in dataclasses.fields(default)}


def _coerce(scenario: str, name: str, value, kind: type):
    try:
        if kind is bool:
            text = str(value).lower()
            if text not in ("true", "false", "1", "0"):
                raise ValueError
            return text in ("true", "1")
        if kind is int:
            number = float(value)
            if number != round(number):
                raise ValueError
            return int(round(number))
        if kind in (float, str):
            return kind(value)
    except ValueError:
        raise ConfigError(f"scenario {scenario!r}: {name} takes a {kind.__name__}, got {value!r}") from None
    raise ConfigError(f"scenario {scenario!r}: {name} is a {kind.__name__}, which an ensemble cannot vary "
                      "(numbers, text and true/false only)")


def _check_names(scenario: str, config_type, names) -> dict[str, type]:
    from fsi.run.scene import check_setting_names
    check_setting_names(scenario, config_type, names)
    return _field_types(config_type)


def grid(scenario: str, config_type, values: dict[str, list]) -> list[Member]:
    """Every combination of the listed values (the first parameter varies slowest)."""
    types = _check_names(scenario, config_type, values)
    for name, listed in values.items():
        if isinstance(listed, tuple) or not listed:
            raise ConfigError(f"--param {name}: a grid takes a list of values V1,V2,...; a range LOW:HIGH "
                              "needs --samples N")
    columns = [[_coerce(scenario, name, v, types[name]) for v in listed] for name, listed in values.items()]
    return [Member(i, dict(zip(values, combination))) for i, combination in enumerate(itertools.product(*columns))]


def latin_hypercube(scenario: str, config_type, ranges: dict[str, tuple[float, float]], samples: int,
                    seed: int) -> list[Member]:
    """`samples` members whose parameters fill the ranges in a Latin
    hypercube (scipy.stats.qmc): each range cut into `samples` equal strata,
    one member in each stratum of each parameter."""
    from scipy.stats import qmc
    types = _check_names(scenario, config_type, ranges)
    if samples < 1:
        raise ConfigError(f"--samples must be at least 1, got {samples}")
    for name, bounds in ranges.items():
        if not isinstance(bounds, tuple):
            raise ConfigError(f"--param {name}: Latin-hypercube sampling takes a range LOW:HIGH")
        if types[name] not in (int, float):
            raise ConfigError(f"--param {name}: {types[name].__name__} settings cannot be sampled from a range")
    unit = qmc.LatinHypercube(d=len(ranges), seed=seed).random(samples)
    low = [bounds[0] for bounds in ranges.values()]
    high = [bounds[1] for bounds in ranges.values()]
    scaled = qmc.scale(unit, low, high)
    members = []
    for index, row in enumerate(scaled):
        parameters = {}
        for name, value in zip(ranges, row):
            parameters[name] = int(round(value)) if types[name] is int else float(value)
        members.append(Member(index, parameters))
    return members


# -- one member ------------------------------------------------------------------
def run_member(scenario: str, parameters: dict, shared: dict, run_dir: str, adapter: str | None = None,
               numba_threads: int | None = None) -> dict:
    """Run one member into run_dir (on a worker); returns its summary."""
    import numba

    from fsi.run.registry import get_scenario
    from fsi.run.runner import run_scene, scenario_recipe
    from fsi.run.scene import configure
    if numba_threads:
        numba.set_num_threads(max(1, min(numba_threads, numba.config.NUMBA_NUM_THREADS)))
    entry = get_scenario(scenario)
    scene = entry.build(configure(entry, **shared, **parameters))
    result = run_scene(scene, run_dir, adapter=adapter, recipe=scenario_recipe(scene, entry.source))
    return result.as_dict()


def valid_summary(run_dir: Path, parameters: dict) -> dict | None:
    """The member's summary.json if it is whole and belongs to these parameters."""
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
        recorded = json.loads((run_dir / "member.json").read_text())
    except (OSError, ValueError):
        return None
    if recorded.get("parameters") != parameters or "status" not in summary or "headline" not in summary:
        return None
    return summary


# -- the ensemble ----------------------------------------------------------------
def _local_client(workers: int | None, members: int):
    from dask.distributed import Client, LocalCluster
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    workers = workers or max(1, min(cores, members))
    if workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {workers}")
    # one task per worker process, its Numba pool sized so that workers x
    # threads does not exceed the cores
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster), max(1, cores // workers)


def run(scenario: str | None, parameters: dict | None = None, out_dir: str | Path = "ensemble", *,
        samples: int | None = None, seed: int = 0, shared: dict | None = None, adapter: str | None = None,
        client=None, scheduler: str | None = None, workers: int | None = None, resume: bool = False,
        plots: bool = True, progress: bool = False) -> list[dict]:
    """Run an ensemble and return its table, one dict per member (the rows
    of ensemble.csv: member, status, error, attempts, the parameters, the
    scalar headline numbers).

    parameters: config field -> list of values (a grid), or -> (low, high)
    with samples=N (a Latin hypercube drawn with seed). shared: settings
    every member gets (dp, end_time_s, or any config field). client: a
    dask.distributed Client to use; else scheduler (an address) or a
    LocalCluster of `workers` processes. resume: take the members from
    out_dir/ensemble.json and run only those without a valid summary."""
    from fsi.run.registry import get_scenario
    out_dir = Path(out_dir)
    if resume:
        manifest = _read_manifest(out_dir)
        if scenario is not None and get_scenario(scenario).source != manifest["scenario"]:
            raise ConfigError(f"{out_dir / MANIFEST} is an ensemble of {manifest['scenario']!r}, not {scenario!r}")
        if parameters:
            raise ConfigError("--resume takes its members from the ensemble's own ensemble.json; drop --param")
        scenario, shared, adapter = manifest["scenario"], manifest["shared"], manifest["adapter"]
        members = [Member(m["index"], m["parameters"]) for m in manifest["members"]]
    else:
        if scenario is None:
            raise ConfigError("name the scenario to run (see fsi list), or give --resume DIR")
        entry = get_scenario(scenario)
        scenario = entry.source              # a file's scene by its full path: the workers find it from anywhere
        shared = dict(shared or {})
        if not parameters:
            raise ConfigError("an ensemble needs at least one --param NAME=VALUES")
        members = (latin_hypercube(scenario, entry.config_type, parameters, samples, seed) if samples is not None
                   else grid(scenario, entry.config_type, parameters))
        _check_shared(scenario, shared)
        if (out_dir / MANIFEST).exists():
            raise ConfigError(f"{out_dir} already holds an ensemble: continue it with --resume {out_dir}, "
                              "or choose another --out")
        _write_manifest(out_dir, scenario, shared, adapter, members, samples, seed)

    rows: dict[int, dict] = {}
    pending = []
    for member in members:
        summary = valid_summary(out_dir / member.name, member.parameters)
        if summary is not None:
            rows[member.index] = _row(member, summary, None, attempts=0)
        else:
            pending.append(member)
    _write_table(out_dir, members, rows)
    if pending:
        own_client = client is None
        numba_threads = None
        if own_client:
            if scheduler:
                from dask.distributed import Client
                client = Client(scheduler)
            else:
                client, numba_threads = _local_client(workers, len(pending))
        try:
            _run_pending(client, scenario, shared, adapter, pending, out_dir, numba_threads, rows, members,
                         progress)
        finally:
            if own_client:
                cluster = getattr(client, "cluster", None)
                client.close()
                if cluster is not None:
                    cluster.close()
    table = [rows[m.index] for m in members]
    if plots:
        plot_ensemble(out_dir, table, list(members[0].parameters) if members else [])
    return table


def _run_pending(client, scenario, shared, adapter, pending, out_dir, numba_threads, rows, members,
                 progress) -> None:
    from dask.distributed import as_completed

    def submit(member, attempt):
        run_dir = out_dir / member.name
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "summary.json").unlink(missing_ok=True)
        (run_dir / "member.json").write_text(json_text({"index": member.index, "parameters": member.parameters,
                                                        "attempt": attempt}) + "\n")
        future = client.submit(run_member, scenario, member.parameters, shared, str(run_dir), adapter,
                               numba_threads, pure=False)    # a fresh key: never a stale result
        futures[future] = (member, attempt)
        return future

    futures: dict = {}
    completed = as_completed([submit(member, 1) for member in pending])
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(pending), unit="member")
    for future in completed:
        member, attempt = futures.pop(future)
        try:
            summary = future.result()
            rows[member.index] = _row(member, summary, None, attempt)
        except Exception as error:              # the member's failure is a result, the ensemble goes on
            message = f"{type(error).__name__}: {error}"
            if attempt < ATTEMPTS and not isinstance(error, ConfigError):
                completed.add(submit(member, attempt + 1))
                continue
            (out_dir / member.name / "error.txt").write_text(message + "\n")
            rows[member.index] = _row(member, None, message, attempt)
        if bar is not None:
            bar.update(1)
        _write_table(out_dir, members, rows)
    if bar is not None:
        bar.close()


def _check_shared(scenario: str, shared: dict) -> None:
    from fsi.run.registry import get_scenario
    from fsi.run.scene import configure
    configure(get_scenario(scenario), **shared)      # raises a ConfigError naming a bad shared setting


def _write_manifest(out_dir: Path, scenario, shared, adapter, members, samples, seed) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"output directory {str(out_dir)!r} cannot be written: {error.strerror or error}") from None
    manifest = {"scenario": scenario, "shared": shared, "adapter": adapter, "samples": samples, "seed": seed,
                "members": [{"index": m.index, "parameters": m.parameters} for m in members]}
    write_text_atomic(out_dir / MANIFEST, json_text(manifest, indent=2) + "\n")


def _read_manifest(out_dir: Path) -> dict:
    try:
        return json.loads((out_dir / MANIFEST).read_text())
    except OSError:
        raise ConfigError(f"{out_dir} holds no ensemble ({MANIFEST} is missing): nothing to resume") from None
    except ValueError as error:
        raise ConfigError(f"{out_dir / MANIFEST} is not valid JSON ({error})") from None


def _row(member: Member, summary: dict | None, error: str | None, attempts: int) -> dict:
    row = {"member": member.name, "status": "failed" if summary is None else summary["status"],
           "error": error or "", "attempts": attempts}
    row.update(member.parameters)
    if summary is not None:
        row.update({"particles": summary.get("particles"), "steps": summary.get("steps"),
                    "wall_s": summary.get("wall_s")})
        for key, value in summary["headline"].items():
            if isinstance(value, (int, float, str, bool)) or value is None:
                row[key] = value
    return row


def _write_table(out_dir: Path, members, rows: dict) -> None:
    write_rows_csv(out_dir / TABLE, [rows.get(m.index) or {"member": m.name, "status": "pending", **m.parameters}
                                     for m in members])


def read_table(out_dir: str | Path) -> list[dict]:
    """ensemble.csv as a list of dicts (numbers parsed)."""
    def parse(value):
        try:
            return float(value) if value not in ("", "True", "False") else value
        except ValueError:
            return value
    with open(Path(out_dir) / TABLE, newline="") as stream:
        return [{k: parse(v) for k, v in row.items()} for row in csv.DictReader(stream)]


# -- plots -------------------------------------------------------------------------
def plot_ensemble(out_dir: Path, table: list[dict], parameter_names: list[str]) -> list[Path]:
    """ensemble_NAME.png for every numeric headline number: a scatter against
    each numeric parameter and its exceedance curve P(X > x)."""
    import numpy as np

    from fsi.run.plots import pyplot, save_figure
    plt = pyplot()

    fixed = {"member", "status", "error", "attempts", "particles", "steps", "wall_s", *parameter_names}
    numeric_parameters = [p for p in parameter_names
                          if all(isinstance(r.get(p), (int, float)) and not isinstance(r.get(p), bool) for r in table)]
    headlines = []
    for row in table:
        headlines.extend(k for k, v in row.items() if k not in fixed and k not in headlines
                         and isinstance(v, (int, float)) and not isinstance(v, bool))
    written = []
    for name in headlines:
        values = np.array([float(r[name]) if isinstance(r.get(name), (int, float)) else np.nan for r in table])
        if not np.isfinite(values).any():
            continue
        panels = len(numeric_parameters) + 1
        figure, axes = plt.subplots(1, panels, figsize=(3.6 * panels, 3.2), squeeze=False)
        for axis, parameter in zip(axes[0], numeric_parameters):
            axis.scatter([r[parameter] for r in table], values, s=18)
            axis.set_xlabel(parameter)
            axis.set_ylabel(name)
        finite = np.sort(values[np.isfinite(values)])
        exceedance = 1.0 - np.arange(len(finite)) / len(finite)     # P(X >= x_i), empirical
        axes[0][-1].step(finite, exceedance, where="post")
        axes[0][-1].set_xlabel(name)
        axes[0][-1].set_ylabel("exceedance probability")
        axes[0][-1].set_ylim(0, 1.05)
        figure.suptitle(f"{name}: {len(finite)} of {len(table)} members")
        written.append(save_figure(figure, out_dir / f"ensemble_{name}.png", dpi=90))
    return written
