"""The resolution advisor: the coarsest particle spacing at which a
validation case meets an accuracy target, and what a run there costs.

    fsi advise CASE --target METRIC=VALUE [--study CSV] [--variant V] [--dp LIST] [--verify] [--json]

The data are runs of one scheme variant at several dp: the rows of a
study.csv written by `fsi study` (--study), or, without one, runs the
advisor makes itself, coarse to fine over the candidates (the case's default
dp times COARSE_FACTORS, or --dp), stopping at the first that meets the
target, since every finer one costs more. The answer is

- measured: the coarsest run that meets the target; its own wall time is the
  estimate (it is the run that was made);
- extrapolated: no run meets it. The error is fitted as A dp^p and the wall
  time as B dp^-q over the runs (least squares in log-log); the fit's dp for
  the target, rounded down to a spacing the case's geometry accepts, with
  the fitted wall time there. A fit whose error does not fall with dp
  (p <= 0) is refused: more particles would not help, another scheme might.
  --verify runs the case at that dp; where it misses (convergence is rarely
  a clean power law), the run joins the data, the laws are fitted again and
  the next finer spacing is tried, up to MAX_REFINEMENTS times, so that the
  advice ends on a run that meets the target or says that none did.
"""
from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from fsi.config import ConfigError

#: the advisor's own runs without --dp: the case's default dp times these, coarse to fine
COARSE_FACTORS = (2.0, 1.5, 4.0 / 3.0, 1.0)
#: spacings tried when rounding an extrapolated dp down: default dp times these
#: with --verify, extrapolate-and-run rounds at most
MAX_REFINEMENTS = 3
SNAP_FACTORS = (4.0, 3.0, 2.5, 2.0, 5.0 / 3.0, 1.5, 4.0 / 3.0, 1.25, 1.0, 0.8, 0.75, 2.0 / 3.0, 0.6, 0.5,
                0.4, 1.0 / 3.0, 0.3, 0.25, 0.2)


@dataclass
class AdviceRun:
    dp: float
    particles: int | None
    steps: int | None
    wall_s: float
    error: float
    status: str = "completed"


@dataclass
class Advice:
    case: str
    variant: str
    metric: str
    target: float
    dp: float
    basis: str                       # "measured" or "extrapolated"
    expected_wall_s: float
    runs: list[AdviceRun]
    error_order: float | None = None      # p of error = A dp^p, where fitted
    cost_exponent: float | None = None    # q of wall = B dp^-q, where fitted
    verified: dict | None = None          # the run at dp when --verify was asked
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


def parse_target(text: str) -> tuple[str, float]:
    """'front_error=0.05' -> ('front_error', 0.05); clear errors otherwise."""
    name, separator, value = text.partition("=")
    name = name.strip()
    if not separator or not name:
        raise ConfigError(f"--target takes METRIC=VALUE, e.g. front_error=0.05; got {text!r}")
    if not name.endswith("_error"):
        raise ConfigError(f"--target names an error metric (one ending in _error, lower is better); got {name!r}")
    try:
        target = float(value)
    except ValueError:
        raise ConfigError(f"--target value {value!r} is not a number") from None
    if not (math.isfinite(target) and target > 0):
        raise ConfigError(f"--target value must be a positive number, got {value!r}")
    return name, target


def runs_from_study(path: str | Path, variant: str, metric: str) -> list[AdviceRun]:
    """The completed runs of `variant` in a study.csv that report `metric`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"study table {path} does not exist (write one with fsi study CASE --out DIR)")
    with open(path, newline="") as table:
        rows = list(csv.DictReader(table))
    if rows and metric not in rows[0]:
        metrics = sorted(k for k in rows[0] if k.endswith("_error"))
        raise ConfigError(f"{path} has no column {metric!r}; its error metrics: {', '.join(metrics) or 'none'}")
    runs = []
    for row in rows:
        if row.get("variant") != variant or row.get("status") != "completed":
            continue
        try:
            runs.append(AdviceRun(dp=float(row["dp"]), particles=int(float(row["particles"])),
                                  steps=int(float(row["steps"])), wall_s=float(row["wall_s"]),
                                  error=float(row[metric])))
        except (KeyError, ValueError):
            continue
    if not runs:
        raise ConfigError(f"{path} holds no completed {variant!r} run with {metric}")
    return sorted(runs, key=lambda r: -r.dp)


def _power_fit(dp: np.ndarray, values: np.ndarray) -> tuple[float, float] | None:
    """(log A, p) of values = A dp^p by least squares in log-log; None with fewer than two dp."""
    usable = (dp > 0) & (values > 0) & np.isfinite(values)
    if len(np.unique(dp[usable])) < 2:
        return None
    slope, intercept = np.polyfit(np.log(dp[usable]), np.log(values[usable]), 1)
    return float(intercept), float(slope)


def _accepted_spacing(case_name: str, scheme: dict, at_most: float, default_dp: float) -> float | None:
    """The largest candidate spacing <= at_most that the case builds."""
    from fsi.validation import get_case
    for factor in SNAP_FACTORS:
        dp = default_dp * factor
        if dp > at_most * (1 + 1e-9):
            continue
        try:
            get_case(case_name, **scheme).build(dp)
        except ConfigError:
            continue
        return dp
    return None


def advise(case_name: str, metric: str, target: float, variant: str = "baseline", study_csv=None,
           dps: list[float] | None = None, verify: bool = False, progress=None) -> Advice:
    from fsi.workflows.study import VARIANTS, WARM_UP_STEPS_S
    from fsi.validation import get_case

    if variant not in VARIANTS:
        raise ConfigError(f"unknown variant {variant!r}; known: {', '.join(VARIANTS)}")
    scheme = VARIANTS[variant]
    case = get_case(case_name, **scheme)
    default_dp = case.default_dp()

    def run_at(dp: float) -> AdviceRun:
        result = get_case(case_name, **scheme).run(dp=dp)
        if metric not in result.metrics:
            known = ", ".join(sorted(k for k in result.metrics if k.endswith("_error")))
            raise ConfigError(f"{case_name} has no metric {metric!r}; its error metrics: {known}")
        run = AdviceRun(dp=dp, particles=result.particles, steps=result.steps, wall_s=result.wall_s,
                        error=float(result.metrics[metric]), status=result.status)
        if progress is not None:
            progress(run)
        return run

    notes = []
    if study_csv is not None:
        runs = runs_from_study(study_csv, variant, metric)
        notes.append(f"data: {len(runs)} {variant} run(s) from {study_csv}")
    else:
        candidates = sorted(dps or [default_dp * f for f in COARSE_FACTORS], reverse=True)
        for dp in candidates:
            if not (math.isfinite(dp) and dp > 0):
                raise ConfigError(f"--dp values must be positive, got {dp}")
        accepted = []
        for dp in candidates:
            try:
                get_case(case_name, **scheme).build(dp)
                accepted.append(dp)
            except ConfigError as error:           # a spacing the case's geometry refuses
                notes.append(f"dp = {dp:.4g} skipped: {error}")
        if not accepted:
            raise ConfigError(f"{case_name} builds at none of the spacings {', '.join(f'{d:.4g}' for d in candidates)}")
        case.run(dp=accepted[0], end_time_s=WARM_UP_STEPS_S)    # compile first, out of the timings
        runs = []
        for dp in accepted:
            runs.append(run_at(dp))
            if runs[-1].status == "completed" and runs[-1].error <= target:
                break
        notes.append(f"data: {len(runs)} run(s) made by the advisor, coarse to fine")

    completed, error_fit, cost_fit = _fits(runs)
    meeting = [r for r in completed if r.error <= target]
    if meeting:
        best = max(meeting, key=lambda r: r.dp)
        advice = Advice(case_name, variant, metric, target, best.dp, "measured", best.wall_s, runs,
                        error_fit[1] if error_fit else None, -cost_fit[1] if cost_fit else None, notes=notes)
        if verify:
            advice.verified = {"dp": best.dp, metric: best.error, "wall_s": best.wall_s,
                               "met": True, "note": "the measured run itself"}
        return advice
    advice = _extrapolate(case_name, scheme, variant, metric, target, runs, default_dp, notes, finer_than=math.inf)
    if not verify:
        return advice
    for _ in range(MAX_REFINEMENTS):
        check = run_at(advice.dp)
        runs.append(check)
        met = check.status == "completed" and check.error <= target
        advice.verified = {"dp": advice.dp, metric: check.error, "wall_s": check.wall_s, "met": met,
                           "status": check.status}
        if met:
            return advice
        try:
            refined = _extrapolate(case_name, scheme, variant, metric, target, runs, default_dp, notes,
                                   finer_than=advice.dp)
        except ConfigError as error:
            notes.append(f"no further refinement: {error}")
            return advice
        refined.verified = advice.verified
        advice = refined
    notes.append(f"stopped after {MAX_REFINEMENTS} extrapolate-and-run rounds without meeting the target")
    return advice


def _fits(runs: list[AdviceRun]):
    """(completed runs, error fit, wall-time fit): each fit (log A, p) of
    A dp^p over the completed runs, None with fewer than two dp."""
    completed = [r for r in runs if r.status == "completed" and math.isfinite(r.error)]
    dp = np.array([r.dp for r in completed])
    return (completed, _power_fit(dp, np.array([r.error for r in completed])),
            _power_fit(dp, np.array([r.wall_s for r in completed])))


def _extrapolate(case_name, scheme, variant, metric, target, runs, default_dp, notes, finer_than) -> Advice:
    """The extrapolated advice from power laws fitted to the completed runs,
    at an accepted spacing below both the fit's dp and `finer_than`."""
    completed, error_fit, cost_fit = _fits(runs)
    if error_fit is None or cost_fit is None:
        raise ConfigError(f"no run meets {metric} <= {target} (best {min((r.error for r in completed), default=math.nan):.4g}) "
                          "and fewer than two resolutions completed to extrapolate from; give more --dp values")
    order = error_fit[1]
    if order <= 0:
        raise ConfigError(f"no run meets {metric} <= {target}, and {metric} does not fall as dp shrinks "
                          f"(fitted order {order:.2f}): a finer resolution would not help; try another variant")
    fitted_dp = math.exp((math.log(target) - error_fit[0]) / order)
    snapped = _accepted_spacing(case_name, scheme, min(fitted_dp, finer_than * (1 - 1e-6)), default_dp)
    if snapped is None:
        raise ConfigError(f"the fit asks for dp <= {min(fitted_dp, finer_than):.4g}, finer than any spacing "
                          f"{case_name} is set up for (down to {default_dp * SNAP_FACTORS[-1]:.4g})")
    expected_wall = math.exp(cost_fit[0] + cost_fit[1] * math.log(snapped))
    notes.append(f"fit over {len(completed)} runs: {metric} = {math.exp(error_fit[0]):.4g} dp^{order:.2f}, "
                 f"reaching {target} at dp = {fitted_dp:.4g}, rounded down to {snapped:.4g}; "
                 f"wall = {math.exp(cost_fit[0]):.4g} dp^{cost_fit[1]:.2f} s")
    return Advice(case_name, variant, metric, target, snapped, "extrapolated", expected_wall, runs,
                  order, -cost_fit[1], notes=notes)


def describe(advice: Advice) -> str:
    lines = [f"{advice.case} ({advice.variant}): {advice.metric} <= {advice.target}"]
    for run in advice.runs:
        mark = "meets" if run.status == "completed" and run.error <= advice.target else "misses"
        lines.append(f"  dp = {run.dp:.4g} m: {advice.metric} = {run.error:.4g} ({mark}), "
                     f"{run.particles} particles, {run.wall_s:.1f} s" + ("" if run.status == "completed"
                                                                          else f" [{run.status}]"))
    lines.extend(f"  {note}" for note in advice.notes)
    basis = "the measured run" if advice.basis == "measured" else "extrapolated from the fits"
    lines.append(f"advice: dp = {advice.dp:.4g} m, expected wall time {advice.expected_wall_s:.1f} s on this "
                 f"machine ({basis})")
    if advice.verified is not None and advice.basis != "measured":
        v = advice.verified
        lines.append(f"verified: at dp = {v['dp']:.4g} m {advice.metric} = {v[advice.metric]:.4g} in "
                     f"{v['wall_s']:.1f} s: {'meets' if v['met'] else 'MISSES'} the target")
    return "\n".join(lines)
