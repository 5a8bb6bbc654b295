"""Active absorption at a piston (fsi.bodies.absorption): the paddle moves
against the elevation that comes back to it, by the transfer function's
inverse at the design frequency, and its correction lives in checkpoints."""
import math

import numpy as np
import pytest

from fsi.bodies.absorption import AbsorbingPiston
from fsi.bodies.waves import PistonRegularWaves
from fsi.config import ConfigError


def piston(period_s=1.0, depth_m=0.15):
    return PistonRegularWaves(wave_height_m=0.03, period_s=period_s, depth_m=depth_m, ramp_s=0.0)


def test_the_paddle_does_not_correct_the_waves_it_makes_itself():
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.02)
    for t in np.arange(0.0, 2.0, 0.01):
        paddle.observe(paddle.target_elevation_m(t), t, 0.01)
    assert paddle.correction_m == 0.0 and paddle.correction_velocity_m_s == 0.0


def test_a_returning_wave_is_met_by_a_paddle_velocity_against_it_once_it_reaches_the_face():
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.15, drift_time_s=1e9)
    returned, dt = 0.004, 1e-3
    start = 0.3
    t = start
    while t < start + 0.5 * paddle.travel_s:         # read at the gauge, not yet at the face
        paddle.observe(paddle.target_elevation_m(t) + returned, t, dt)
        t += dt
    assert paddle.correction_velocity_m_s == 0.0
    while t < start + 2 * paddle.travel_s:
        paddle.observe(paddle.target_elevation_m(t) + returned, t, dt)
        t += dt
    assert paddle.correction_velocity_m_s == pytest.approx(-paddle.gain_per_s * returned)
    t -= dt
    moved = paddle.state(t)
    assert moved.linear_velocity_m_s[0] == pytest.approx(paddle.target.state(t).linear_velocity_m_s[0]
                                                         + paddle.correction_velocity_m_s)
    assert moved.position_m[0] == pytest.approx(paddle.target.state(t).position_m[0] + paddle.correction_m)
    assert paddle.correction_m < 0.0


def test_in_shallow_water_the_gain_is_the_awas_one_sqrt_g_over_d():
    depth = 0.1
    paddle = AbsorbingPiston(piston(period_s=40.0, depth_m=depth), gauge_offset_m=0.02)
    assert paddle.gain_per_s == pytest.approx(math.sqrt(9.81 / depth), rel=0.01)


def test_the_correction_drifts_back_to_the_rest_position():
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.02, drift_time_s=0.5)
    paddle.correction_m = 0.01
    for t in np.arange(0.0, 5.0, 0.01):
        paddle.observe(paddle.target_elevation_m(t), t, 0.01)
    assert abs(paddle.correction_m) < 1e-5


def test_a_paddle_that_reads_nothing_in_front_of_it_is_refused():
    with pytest.raises(ConfigError, match="gauge_offset_m"):
        AbsorbingPiston(piston(), gauge_offset_m=0.0)


def test_a_run_with_an_absorbing_paddle_reads_the_water_and_checkpoints_its_correction():
    from fsi.system import Simulation
    from fsi.validation.wave_absorption import WaveAbsorption2D, WaveAbsorptionConfig
    flume = WaveAbsorption2D(WaveAbsorptionConfig(sound_speed_over_wave_speed=11.0))     # 1 % clear of the limit
    case = flume.build(0.03, damped=False, absorbing=True)
    simulation = Simulation(case)
    (paddle,) = simulation.absorbers.values()
    while simulation.time_s < 1.5 * paddle.travel_s:    # past the gauge-to-face delay
        simulation.step()
    assert paddle.correction_velocity_m_s != 0.0          # it read an elevation and answered it
    scalars = simulation.checkpoint_scalars()
    assert scalars["absorbers"][0][:2] == [paddle.correction_m, paddle.correction_velocity_m_s]
    again = Simulation(flume.build(0.03, damped=False, absorbing=True))
    again.restore_scalars(scalars)
    (restored,) = again.absorbers.values()
    assert (restored.correction_m, restored.correction_velocity_m_s) == (paddle.correction_m,
                                                                         paddle.correction_velocity_m_s)
    assert restored.history == paddle.history and len(paddle.history) >= 2
