"""Speed against accuracy: a validation case over resolutions and scheme
variants, one row per run, and a chart of error against wall time.

    fsi study CASE [--dp LIST] [--variants LIST] [--out DIR]

OUT/study.csv       variant, dp, particles, steps, wall_s, status, passed and
                    every metric of the case (rewritten after each run)
OUT/study_METRIC.png for each *_error metric: error against wall time,
                    log-log, each point labelled, the Pareto front (no other
                    run is both faster and more accurate) drawn through

Each run is timed after a short untimed run of the same variant, so that
Numba's compilation (or loading its cache) stays out of the wall times.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from fsi.config import ConfigError
from fsi.run.io import write_rows_csv

#: scheme variants: name -> the options it changes from the case's own scheme
VARIANTS: dict[str, dict] = {
    "baseline": {},
    "wendland": {"kernel": "wendland"},
    "cubic": {"kernel": "cubic"},
    "no_shepard": {"shepard_every_steps": 0},
    "diffusion": {"density_diffusion": "fourtakas"},
    "symplectic": {"integrator": "symplectic"},
    "mdbc": {"wall_treatment": "mdbc"},
    "shifting": {"shifting_coefficient": 2.0},
}
#: with no --dp: the case's default dp times these (coarse to fine)
DEFAULT_DP_FACTORS = (2.0, 4.0 / 3.0, 1.0)     # whole fractions of the usual case sizes
#: with no --variants: the baseline at every dp, these at the coarsest
DEFAULT_VARIANTS = ("baseline", "wendland", "symplectic", "diffusion")
WARM_UP_STEPS_S = 1e-3           # simulated seconds of the untimed run


@dataclass(frozen=True)
class StudyPoint:
    variant: str
    dp: float


def plan(case_name: str, dps: list[float] | None, variants: list[str] | None) -> list[StudyPoint]:
    """The runs: every variant at every dp given; by default the baseline at
    three resolutions and three more variants at the coarsest."""
    from fsi.validation import get_case
    case = get_case(case_name)
    unknown = sorted(set(variants or []) - set(VARIANTS))
    if unknown:
        raise ConfigError(f"unknown variant {', '.join(unknown)}; known: {', '.join(VARIANTS)}")
    for dp in dps or []:
        if not (math.isfinite(dp) and dp > 0):
            raise ConfigError(f"--dp values must be positive, got {dp}")
    if dps is None:
        dps = [case.default_dp() * factor for factor in DEFAULT_DP_FACTORS]
        if variants is None:
            return ([StudyPoint("baseline", dp) for dp in dps]
                    + [StudyPoint(v, dps[0]) for v in DEFAULT_VARIANTS if v != "baseline"])
    return [StudyPoint(v, dp) for v in (variants or ["baseline"]) for dp in dps]


def run_study(case_name: str, points: list[StudyPoint], out_dir: str | Path, progress=None) -> list[dict]:
    from fsi.run.runner import writable_directory
    from fsi.validation import get_case
    out_dir = writable_directory(out_dir)
    rows: list[dict] = []
    warmed: set[str] = set()
    for point in points:
        case = get_case(case_name, **VARIANTS[point.variant])
        if point.variant not in warmed:
            case.run(dp=max(p.dp for p in points), end_time_s=WARM_UP_STEPS_S)
            warmed.add(point.variant)
        try:
            result = case.run(dp=point.dp)
            row = {"variant": point.variant, "dp": point.dp, "particles": result.particles,
                   "steps": result.steps, "wall_s": result.wall_s, "status": result.status,
                   "passed": result.passed, **result.metrics}
        except ConfigError as error:            # e.g. a dp the case's geometry refuses
            row = {"variant": point.variant, "dp": point.dp, "status": f"refused: {error}"}
        rows.append(row)
        write_rows_csv(out_dir / "study.csv", rows)
        if progress is not None:
            progress(row)
    plot_study(out_dir, case_name, rows)
    return rows


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the (cost, error) points that no other point beats on both,
    in order of cost."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def plot_study(out_dir: Path, case_name: str, rows: list[dict]) -> list[Path]:
    from fsi.run.plots import pyplot, save_figure
    plt = pyplot()
    metrics = []
    for row in rows:
        metrics.extend(k for k in row if k.endswith("_error") and k not in metrics)
    written = []
    for metric in metrics:
        usable = [r for r in rows if isinstance(r.get(metric), (int, float)) and math.isfinite(r[metric])
                  and r[metric] > 0 and r.get("wall_s")]
        if not usable:
            continue
        figure, axis = plt.subplots(figsize=(6.4, 4.6))
        variants = list(dict.fromkeys(r["variant"] for r in usable))
        for variant in variants:
            chosen = [r for r in usable if r["variant"] == variant]
            axis.scatter([r["wall_s"] for r in chosen], [r[metric] for r in chosen], label=variant, s=28)
        for r in usable:
            axis.annotate(f"{r['variant']} dp={r['dp']:.3g}", (r["wall_s"], r[metric]), fontsize=7,
                          xytext=(4, 3), textcoords="offset points")
        front = pareto_front([(r["wall_s"], r[metric]) for r in usable])
        axis.plot([usable[i]["wall_s"] for i in front], [usable[i][metric] for i in front], "k--", lw=1,
                  label="Pareto front")
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.set_xlabel("wall time [s] (2 cores)")
        axis.set_ylabel(metric)
        axis.set_title(f"{case_name}: {metric} against cost")
        axis.legend(fontsize=8)
        written.append(save_figure(figure, out_dir / f"study_{metric}.png", dpi=100))
    return written
