"""The car_sliding validation (fsi.validation.car_sliding): its reference
read from the UFD-stability table, its channel and car as built, how it
finds the sliding onset in a run's record, and its refusals."""
import math

import numpy as np
import pytest

from fsi.config import ConfigError
from fsi.validation.car_sliding import CarSliding, CarSlidingConfig, ufd_sliding_velocity_m_s

COARSE_DP = 0.0075


def test_the_reference_is_the_yaris_sliding_limit_of_the_table():
    # the values the design notes give from the same CSV (full scale)
    assert ufd_sliding_velocity_m_s(0.2) == pytest.approx(3.74, abs=0.01)
    assert ufd_sliding_velocity_m_s(0.3) == pytest.approx(2.21, abs=0.01)
    assert ufd_sliding_velocity_m_s(0.4) == pytest.approx(1.38, abs=0.01)
    assert 0.7619 < ufd_sliding_velocity_m_s(0.5) < 0.7857     # between the rows at 0.5016 and 0.4976 m
    assert math.isnan(ufd_sliding_velocity_m_s(0.7))          # above flotation: no sliding limit


def test_the_car_stands_side_on_held_in_a_channel_already_flowing():
    case_ = CarSliding()
    config = case_.config
    case = case_.build_depth(COARSE_DP, 0.4)
    spec = case.bodies[0]
    assert spec.held_until_s == config.hold_s and not spec.contact_by_particles
    lower, upper = spec.geometry.bounds
    along_y, across_x = upper[1] - lower[1], upper[0] - lower[0]
    assert along_y == pytest.approx(config.car.length_m / config.scale, rel=1e-6)
    assert across_x == pytest.approx(config.car.width_m / config.scale, rel=1e-6)
    assert lower[0] == pytest.approx(config.approach_m, rel=1e-6)
    state = case.state
    start = case_.reference_velocity_m_s(0.4) * config.start_fraction
    np.testing.assert_allclose(state.velocity[state.fluid, 0], start)
    # the inlet's law: the start velocity through the hold, the end one after the ramp
    inflow = case_.inflow(0.4)
    assert inflow(0.5 * config.hold_s) == pytest.approx(start)
    assert inflow(config.hold_s + config.ramp_s + 1.0) == pytest.approx(
        case_.reference_velocity_m_s(0.4) * config.end_fraction)
    assert case.parameters.wall_viscosity_factor == 0.0


class _Record:
    def __init__(self, **columns):
        self.columns = {name: np.asarray(values, dtype=float) for name, values in columns.items()}

    def column(self, name):
        return self.columns[name]


def test_the_onset_is_the_approach_flow_when_the_car_has_moved_the_threshold():
    config = CarSlidingConfig(hold_s=0.3, slid_full_m=0.05)
    scale = config.scale
    t = np.arange(0.0, 1.0, 0.01)
    velocity = 0.2 + 0.5 * t                                   # lab, m/s
    moved = np.where(t > 0.6, (t - 0.6) * 0.02, 0.0)           # lab, m: 0.05 m full scale at t = 0.725
    record = _Record(time_s=t, approach_velocity_m_s=velocity, approach_depth_m=np.full_like(t, 0.35 / scale),
                     car_x_m=1.0 + moved, car_y_m=np.zeros_like(t))
    onset = CarSliding(config).onset(record)
    assert onset["slid"]
    assert onset["time_s"] == pytest.approx(0.73, abs=0.006)
    assert onset["velocity_m_s"] == pytest.approx((0.2 + 0.5 * 0.71) * math.sqrt(scale), rel=0.03)
    assert onset["depth_m"] == pytest.approx(0.35)
    still = _Record(time_s=t, approach_velocity_m_s=velocity, approach_depth_m=np.full_like(t, 0.35 / scale),
                    car_x_m=np.ones_like(t), car_y_m=np.zeros_like(t))
    held = CarSliding(config).onset(still)
    assert not held["slid"] and math.isnan(held["velocity_m_s"])
    assert held["held_velocity_m_s"] == pytest.approx(velocity[-1] * math.sqrt(scale))


@pytest.mark.parametrize("change, message", [
    (dict(depths_full_m=(0.3, 2.0)), "between 0 and the car's height"),
    (dict(depths_full_m=()), "between 0 and the car's height"),
    (dict(start_fraction=1.5, end_fraction=1.2), "start_fraction < end_fraction"),
    (dict(width_over_car_length=0.9), "wider than the car is long"),
    (dict(ramp_s=0.0), "ramp_s must be positive"),
])
def test_a_bad_configuration_is_refused_naming_it(change, message):
    with pytest.raises(ConfigError, match=message):
        CarSlidingConfig(**change)


def test_a_depth_without_a_reference_is_refused_at_build():
    case_ = CarSliding(CarSlidingConfig(depths_full_m=(0.7,)))
    with pytest.raises(ConfigError, match="no sliding velocity at 0.7 m"):
        case_.build_depth(COARSE_DP, 0.7)


def test_the_worst_depth_is_judged_and_a_car_that_never_slid_fails():
    case_ = CarSliding()
    slid = {"slid": True, "velocity_m_s": 2.0, "depth_m": 0.3, "time_s": 1.0, "held_velocity_m_s": 1.9}
    fast = {"slid": True, "velocity_m_s": 1.8, "depth_m": 0.4, "time_s": 1.2, "held_velocity_m_s": 1.7}
    metrics = case_.judge_onsets([(0.3, slid), (0.4, fast)])
    worse = abs(1.8 - ufd_sliding_velocity_m_s(0.4)) / ufd_sliding_velocity_m_s(0.4)
    assert metrics["sliding_velocity_error"] == pytest.approx(worse)
    assert metrics["sliding_velocity_error_0.3m"] < worse
    never = {"slid": False, "velocity_m_s": math.nan, "depth_m": 0.4, "time_s": math.nan, "held_velocity_m_s": 0.9}
    metrics = case_.judge_onsets([(0.3, slid), (0.4, never)])
    assert math.isnan(metrics["sliding_velocity_error"]) and not metrics["sliding_velocity_error"] <= 0.25
    assert metrics["fastest_withstood_full_m_s_0.4m"] == 0.9
