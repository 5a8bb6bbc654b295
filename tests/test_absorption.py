"""Active absorption at a piston (fsi.bodies.absorption): the paddle moves
against the elevation that comes back to it, by the transfer function's
inverse at the design frequency, and its correction lives in checkpoints."""
import json
import math

import numpy as np
import pytest

from fsi.bodies.absorption import AbsorbingPiston
from fsi.bodies.waves import PistonRegularWaves
from fsi.config import ConfigError


def piston(period_s=1.0, depth_m=0.15):
    return PistonRegularWaves(wave_height_m=0.03, period_s=period_s, depth_m=depth_m, ramp_s=0.0)


EFFICIENCY, LAG_RAD = 0.6, 0.3         # a paddle that makes 60 % of linear theory's wave, 0.3 rad behind


def made_by_the_paddle(paddle, time_s, efficiency=EFFICIENCY, lag_rad=LAG_RAD):
    """The elevation [m] at the gauge of a paddle whose wave is `efficiency`
    of linear theory's, `lag_rad` behind its velocity: its whole motion,
    target and correction."""
    velocity, quadrature = paddle._basis(time_s)
    velocity += paddle.correction_velocity_m_s
    quadrature += paddle.omega_rad_s * paddle.correction_m
    linear = 1 / paddle.linear_gain_per_s
    return efficiency * linear * (math.cos(lag_rad) * velocity + math.sin(lag_rad) * quadrature)


def calibrated(paddle, dt=1e-3, **transfer):
    t = 0.0
    while t <= paddle.calibration_s[1] + dt:
        paddle.observe(made_by_the_paddle(paddle, t, **transfer), t, dt)
        t += dt
    return t


def test_the_paddle_measures_its_own_transfer_function_before_it_absorbs():
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.02)
    assert paddle.gain_per_s == 0.0 and paddle.response is None
    calibrated(paddle, efficiency=0.6, lag_rad=0.3)
    alpha, beta = paddle.response
    linear = 1 / paddle.linear_gain_per_s
    assert math.hypot(alpha, beta) == pytest.approx(0.6 * linear, rel=1e-3)
    assert math.atan2(beta, alpha) == pytest.approx(0.3, abs=1e-3)
    assert paddle.gain_per_s == pytest.approx(paddle.linear_gain_per_s / 0.6, rel=1e-3)


def test_the_paddle_does_not_correct_the_waves_it_makes_itself():
    """Where linear theory's wave would read 40 % of the paddle's as coming
    back, the measured transfer function reads none."""
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.02)
    t = calibrated(paddle)
    largest = 0.0
    while t < 8.0:
        paddle.observe(made_by_the_paddle(paddle, t), t, 1e-3)
        largest = max(largest, abs(paddle.correction_velocity_m_s))
        t += 1e-3
    velocity_amplitude = paddle.omega_rad_s * paddle.target.stroke_m / 2
    assert largest < 1e-3 * velocity_amplitude


def reflected_by_the_paddle(offset_m, periods=12, dt=1e-3):
    """A toy flume: a regular wave of amplitude a comes in to a calibrated
    paddle; its gauge reads the paddle's own wave (made_by_the_paddle) plus
    the standing wave of the incoming one reflected as from a fixed wall;
    what the paddle sends back is that reflection plus its correction's own
    wave. Returns (the amplitude sent back over the last period) / a."""
    paddle = AbsorbingPiston(piston(), gauge_offset_m=offset_m, drift_time_s=1e9)
    t = calibrated(paddle, dt)
    amplitude, omega, k = 0.005, paddle.omega_rad_s, paddle.target.wave_number_m
    sent_back = []
    end = t + periods * paddle.target.period_s
    while t < end:
        incoming_at_face = amplitude * math.sin(omega * (t - t0)) if (t0 := 4.0) <= t else 0.0
        own = made_by_the_paddle(paddle, t)
        paddle.observe(own + 2 * math.cos(k * offset_m) * incoming_at_face, t, dt)
        # at the gauge: the fixed wall's reflection of the incoming wave (x0 later) and the correction's wave
        correction = (EFFICIENCY / paddle.linear_gain_per_s * (math.cos(LAG_RAD) * paddle.correction_velocity_m_s
                         + math.sin(LAG_RAD) * omega * paddle.correction_m))
        delayed = amplitude * math.sin(omega * (t - t0) - k * offset_m) if t - t0 >= paddle.travel_s else 0.0
        sent_back.append(delayed + correction)
        t += dt
    last = np.array(sent_back[-int(paddle.target.period_s / dt):])
    return 0.5 * (last.max() - last.min()) / amplitude


@pytest.mark.parametrize("offset_m", [0.02, 0.15])
def test_a_wave_coming_back_leaves_through_the_paddle(offset_m):
    """A fixed paddle sends it all back (1); the absorbing one, a few per cent."""
    assert reflected_by_the_paddle(offset_m) < 0.03


def test_a_returning_wave_is_met_by_a_paddle_velocity_against_it_once_its_delay_has_passed():
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.15, drift_time_s=1e9)
    dt = 1e-3
    t = calibrated(paddle, dt)
    incoming = 0.004
    start = t
    while t < start + 0.5 * paddle.travel_s:         # within the gauge-to-face delay: no answer yet
        paddle.observe(made_by_the_paddle(paddle, t) + paddle.standing_factor * incoming, t, dt)
        t += dt
    assert abs(paddle.correction_velocity_m_s) < 1e-9
    while t < start + 2 * paddle.travel_s:
        paddle.observe(made_by_the_paddle(paddle, t) + paddle.standing_factor * incoming, t, dt)
        t += dt
    alpha, beta = paddle.response
    expected = -(incoming + beta * paddle.omega_rad_s * paddle.correction_m) / alpha
    assert paddle.correction_velocity_m_s + paddle.correction_m / paddle.drift_time_s == pytest.approx(
        expected, rel=1e-2)
    assert paddle.correction_velocity_m_s < 0.0        # against the wave coming in
    t -= dt
    moved = paddle.state(t)
    assert moved.linear_velocity_m_s[0] == pytest.approx(paddle.target.state(t).linear_velocity_m_s[0]
                                                         + paddle.correction_velocity_m_s)
    assert moved.position_m[0] == pytest.approx(paddle.target.state(t).position_m[0] + paddle.correction_m)


def test_in_shallow_water_linear_theory_gives_the_awas_gain_sqrt_g_over_d():
    depth = 0.1
    paddle = AbsorbingPiston(piston(period_s=40.0, depth_m=depth), gauge_offset_m=0.02)
    assert paddle.linear_gain_per_s == pytest.approx(math.sqrt(9.81 / depth), rel=0.01)


def test_the_correction_drifts_back_to_the_rest_position():
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.02, drift_time_s=0.5)
    t = calibrated(paddle, 0.01)
    paddle.correction_m = 0.01          # displaced, with nothing coming in
    while t < 8.0:
        paddle.observe(made_by_the_paddle(paddle, t), t, 0.01)
        t += 0.01
    assert abs(paddle.correction_m) < 1e-5


def test_a_paddle_that_reads_nothing_in_front_of_it_is_refused():
    with pytest.raises(ConfigError, match="gauge_offset_m"):
        AbsorbingPiston(piston(), gauge_offset_m=0.0)
    with pytest.raises(ConfigError, match="calibration_periods"):
        AbsorbingPiston(piston(), gauge_offset_m=0.02, calibration_periods=0.5)


def test_a_paddle_whose_gauge_stayed_dry_says_so():
    paddle = AbsorbingPiston(piston(), gauge_offset_m=0.02)
    with pytest.raises(ConfigError, match="read no water"):
        for t in np.arange(0.0, paddle.calibration_s[1] + 0.1, 0.01):
            paddle.observe(float("nan"), t, 0.01)


def test_a_run_with_an_absorbing_paddle_reads_the_water_and_checkpoints_its_correction():
    from fsi.system import Simulation
    from fsi.validation.wave_absorption import WaveAbsorption2D, WaveAbsorptionConfig
    flume = WaveAbsorption2D(WaveAbsorptionConfig(sound_speed_over_wave_speed=11.0))     # 1 % clear of the limit
    case = flume.build(0.03, damped=False, absorbing=True)
    simulation = Simulation(case)
    (paddle,) = simulation.absorbers.values()
    while simulation.time_s < paddle.calibration_s[1] + 1.5 * paddle.travel_s:   # measured, and past the delay
        simulation.step()
    assert paddle.response is not None and paddle.correction_velocity_m_s != 0.0   # it read the water and answered
    # the paddle makes less than linear theory's wave, not nothing
    assert 0.2 * paddle.linear_gain_per_s < paddle.gain_per_s < 5 * paddle.linear_gain_per_s
    scalars = json.loads(json.dumps(simulation.checkpoint_scalars()))          # as a checkpoint file keeps them
    again = Simulation(flume.build(0.03, damped=False, absorbing=True))
    again.restore_scalars(scalars)
    (restored,) = again.absorbers.values()
    assert (restored.correction_m, restored.correction_velocity_m_s) == (paddle.correction_m,
                                                                         paddle.correction_velocity_m_s)
    assert restored.response == paddle.response and restored.fit_sums == paddle.fit_sums
    assert restored.history == paddle.history and len(paddle.history) >= 2
