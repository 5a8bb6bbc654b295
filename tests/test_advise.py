"""The resolution advisor picks the coarsest dp that meets an error target,
extrapolates a convergent error when no run meets it, and refuses what it
cannot answer."""
import math

import pytest

from fsi.workflows.advise import Advice, advise, describe, parse_target, runs_from_study
from fsi.config import ConfigError
from fsi.run.io import write_rows_csv


def _study(tmp_path, rows):
    path = tmp_path / "study.csv"
    write_rows_csv(path, [{"variant": "baseline", "status": "completed", "particles": 100, "steps": 10, **r}
                          for r in rows])
    return path


def test_the_coarsest_measured_run_that_meets_the_target_is_the_advice(tmp_path):
    path = _study(tmp_path, [{"dp": 0.05, "wall_s": 5.0, "pressure_error": 0.009},
                             {"dp": 0.04, "wall_s": 11.0, "pressure_error": 0.0068},
                             {"dp": 0.025, "wall_s": 40.0, "pressure_error": 0.0046}])
    advice = advise("hydrostatic2d", "pressure_error", 0.007, study_csv=path)
    assert advice.basis == "measured"
    assert advice.dp == pytest.approx(0.04)
    assert advice.expected_wall_s == pytest.approx(11.0)
    assert "dp = 0.04 m" in describe(advice)


def test_a_convergent_error_is_extrapolated_and_rounded_to_a_spacing_the_case_builds(tmp_path):
    # error = 0.2 dp (order 1), wall = 0.001 dp^-3: the target 0.004 needs dp = 0.02
    rows = [{"dp": dp, "wall_s": 1e-3 * dp ** -3, "pressure_error": 0.2 * dp} for dp in (0.05, 0.04, 1 / 30)]
    advice = advise("hydrostatic2d", "pressure_error", 0.0041, study_csv=_study(tmp_path, rows))
    assert advice.basis == "extrapolated"
    assert advice.error_order == pytest.approx(1.0, abs=1e-6)
    assert advice.cost_exponent == pytest.approx(3.0, abs=1e-6)
    assert advice.dp <= 0.0205                      # rounded down, never up
    assert advice.dp >= 0.0125                      # to the nearest accepted spacing below
    assert advice.expected_wall_s == pytest.approx(1e-3 * advice.dp ** -3, rel=1e-6)


def test_an_error_that_does_not_fall_with_dp_is_refused(tmp_path):
    rows = [{"dp": dp, "wall_s": 1.0 / dp, "front_error": 0.1 + 2 * (0.01 - dp)} for dp in (0.008, 0.006, 0.004)]
    with pytest.raises(ConfigError, match="does not fall as dp shrinks"):
        advise("dambreak2d", "front_error", 0.01, study_csv=_study(tmp_path, rows))


@pytest.mark.parametrize("text, message", [("front_error", "METRIC=VALUE"), ("peak_time=1", "error metric"),
                                           ("front_error=abc", "not a number"), ("front_error=-1", "positive")])
def test_bad_targets_are_named(text, message):
    with pytest.raises(ConfigError, match=message):
        parse_target(text)


def test_a_study_without_the_metric_is_a_clear_error(tmp_path):
    path = _study(tmp_path, [{"dp": 0.05, "wall_s": 5.0, "pressure_error": 0.009}])
    with pytest.raises(ConfigError, match="no column 'front_error'"):
        runs_from_study(path, "baseline", "front_error")
    with pytest.raises(ConfigError, match="does not exist"):
        runs_from_study(tmp_path / "missing.csv", "baseline", "pressure_error")


def test_the_advisor_runs_the_case_coarse_to_fine_and_stops_at_the_first_that_meets(tmp_path):
    """A real, coarse hydrostatic case: the first (coarsest) dp already meets a loose target."""
    advice = advise("hydrostatic2d", "pressure_error", 0.05, dps=[0.05, 0.1])
    assert [run.dp for run in advice.runs] == [0.1]         # coarse first, then stop
    assert advice.basis == "measured" and advice.dp == 0.1
    assert 0 < advice.runs[0].error <= 0.05
    assert math.isfinite(advice.expected_wall_s) and advice.expected_wall_s > 0
    assert isinstance(advice, Advice) and advice.as_dict()["metric"] == "pressure_error"


class _SlowlyConvergingCase:
    """error = 0.001 + 0.1 dp: a power law fits it only roughly, so a first
    extrapolation falls short and the advisor must refine."""

    def default_dp(self):
        return 0.04

    def build(self, dp):
        return None

    def run(self, dp, end_time_s=None):
        from types import SimpleNamespace
        return SimpleNamespace(metrics={"fake_error": 0.001 + 0.1 * dp}, particles=int(1 / dp ** 2), steps=100,
                               wall_s=1e-4 * dp ** -3, status="completed")


def test_verify_refines_until_a_run_meets_the_target(monkeypatch):
    import fsi.validation
    monkeypatch.setattr(fsi.validation, "get_case", lambda name, **scheme: _SlowlyConvergingCase())
    advice = advise("fake", "fake_error", 0.0021, dps=[0.08, 0.06, 0.04], verify=True)
    assert advice.verified["met"] is True
    assert advice.verified["fake_error"] <= 0.0021
    assert advice.dp == advice.verified["dp"] and advice.dp <= 0.011       # 0.001 + 0.1 dp <= 0.0021
    assert len(advice.runs) > 4                  # the three given, and more than one verification
