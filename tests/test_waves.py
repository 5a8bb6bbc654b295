"""Wavemaker theory: the dispersion relation, Biesel's transfer function in
its limits, Goring's solitary-wave paddle stroke and speed."""
import math

import numpy as np
import pytest

from fsi.config import ConfigError
from fsi.bodies.waves import GoringSolitaryWave, PistonRegularWaves, piston_height_to_stroke, wave_number

G = 9.81


@pytest.mark.parametrize("period, depth", [(0.8, 0.3), (1.5, 0.25), (3.0, 0.1)])
def test_wave_number_solves_the_dispersion_relation(period, depth):
    k = wave_number(period, depth)
    assert (2 * math.pi / period) ** 2 == pytest.approx(G * k * math.tanh(k * depth), rel=1e-12)


def test_biesel_piston_limits():
    # shallow water: H / S -> k d (the piston pushes the whole column); deep: -> 2
    assert piston_height_to_stroke(1e-3, 1.0) == pytest.approx(1e-3, rel=1e-3)
    assert piston_height_to_stroke(20.0, 1.0) == pytest.approx(2.0, rel=1e-6)


def test_regular_paddle_ramps_up_and_then_moves_with_the_stroke():
    paddle = PistonRegularWaves(wave_height_m=0.05, period_s=1.0, depth_m=0.25)
    assert paddle.state(0.0).position_m[0] == 0.0 and paddle.state(0.0).linear_velocity_m_s[0] == 0.0
    times = np.linspace(3.0, 4.0, 2001)
    x = np.array([paddle.state(t).position_m[0] for t in times])
    assert x.max() - x.min() == pytest.approx(paddle.stroke_m, rel=1e-4)
    # the velocity is the derivative of the position
    u = np.array([paddle.state(t).linear_velocity_m_s[0] for t in times])
    np.testing.assert_allclose(np.gradient(x, times)[1:-1], u[1:-1], atol=1e-3 * np.abs(u).max())


def test_goring_paddle_stroke_and_peak_speed():
    height, depth = 0.04, 0.1
    paddle = GoringSolitaryWave(height, depth)
    # the stroke tends to sqrt(16 H d / 3) (Goring 1978); the paddle's peak speed is c H / (d + H)
    assert paddle.stroke_m == pytest.approx(math.sqrt(16 * height * depth / 3), rel=0.01)
    times = np.linspace(0.0, paddle.duration_s, 4000)
    speed = np.array([paddle.state(t).linear_velocity_m_s[0] for t in times])
    assert speed.max() == pytest.approx(paddle.celerity_m_s * height / (depth + height), rel=1e-3)
    assert paddle.state(-1.0).position_m[0] == 0.0
    assert paddle.state(paddle.duration_s + 1.0).linear_velocity_m_s[0] == 0.0


def test_a_breaking_solitary_wave_is_refused():
    with pytest.raises(ConfigError, match="breaks"):
        GoringSolitaryWave(0.08, 0.1)
