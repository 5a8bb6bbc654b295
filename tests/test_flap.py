"""The flap wavemaker (fsi.bodies.waves): its transfer function against
Dean & Dalrymple's bottom-hinged flap and its limits, the regular and the
measured-signal paddle's angle and rate, the CSV it reads, and a paddle
block turned about its hinge in a run."""
import math

import numpy as np
import pytest

from fsi.bodies.waves import (FlapFromSeries, FlapRegularWaves, flap_height_to_stroke, piston_height_to_stroke,
                              wave_number)
from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, RunControl, SPHParameters, dam_break_sound_speed
from fsi.sph.particles import ParticleKind
from fsi.system import Simulation


def dean_dalrymple_bottom_hinged(kd: float) -> float:
    """Their flap hinged at the bottom: H/S = 4 sinh(kd)/kd (kd sinh kd - cosh kd + 1)/(sinh 2kd + 2kd)."""
    return 4 * math.sinh(kd) / kd * (kd * math.sinh(kd) - math.cosh(kd) + 1) / (math.sinh(2 * kd) + 2 * kd)


@pytest.mark.parametrize("kd", [0.3, 1.0, 2.5])
def test_a_flap_hinged_at_the_bottom_is_dean_and_dalrymples(kd):
    assert flap_height_to_stroke(kd, 1.0, 0.0) == pytest.approx(dean_dalrymple_bottom_hinged(kd), rel=1e-12)


def test_the_transfer_function_has_the_limits_of_linear_theory():
    # shallow water: a bottom-hinged flap makes half the piston's wave, kd / 2 against kd
    assert flap_height_to_stroke(1e-3, 1.0) == pytest.approx(0.5e-3, rel=1e-3)
    assert piston_height_to_stroke(1e-3, 1.0) == pytest.approx(1e-3, rel=1e-3)
    # deep water: the water moves only near the surface, where flap and piston move alike
    assert flap_height_to_stroke(20.0, 1.0) == pytest.approx(2.0, rel=0.06)
    # a hinge above the bottom moves less water below it than a bottom hinge: a smaller wave per stroke
    k = wave_number(1.158, 1.0)
    assert flap_height_to_stroke(k, 1.0, 0.1) < flap_height_to_stroke(k, 1.0, 0.0) < piston_height_to_stroke(k, 1.0)


def test_a_regular_flap_turns_by_the_stroke_at_the_surface_and_its_rate_is_the_angles():
    flap = FlapRegularWaves(wave_height_m=0.04, period_s=1.158, depth_m=1.0, hinge_m=(0.0, 0.0, 0.1))
    amplitude = math.atan(0.5 * flap.stroke_m / 0.9)
    t = 3.0 * 1.158 + 0.25 * 1.158                     # past the two-period ramp, at a crest of the motion
    state = flap.state(t)
    angle = 2 * math.atan2(state.orientation_wxyz[2], state.orientation_wxyz[0])
    assert angle == pytest.approx(amplitude, rel=1e-9)
    assert flap.stroke_m == pytest.approx(0.04 / flap_height_to_stroke(flap.wave_number_m, 1.0, 0.1))
    e = 1e-6
    rate = (2 * math.atan2(flap.state(1.3 + e).orientation_wxyz[2], flap.state(1.3 + e).orientation_wxyz[0])
            - 2 * math.atan2(flap.state(1.3 - e).orientation_wxyz[2], flap.state(1.3 - e).orientation_wxyz[0])) / (2 * e)
    assert flap.state(1.3).angular_velocity_rad_s[1] == pytest.approx(rate, rel=1e-6)
    assert flap.state(0.0).angular_velocity_rad_s.tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(state.position_m, [0.0, 0.0, 0.1])        # it turns about its hinge


def test_a_flap_from_a_signal_turns_so_that_the_paddle_passes_through_the_measured_position():
    flap = FlapFromSeries((0.0, 0.0, 0.1), 1.5, np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.03, -0.03]))
    state = flap.state(0.5)
    angle = 2 * math.atan2(state.orientation_wxyz[2], state.orientation_wxyz[0])
    assert 1.5 * math.tan(angle) == pytest.approx(0.015, rel=1e-12)   # X = arm tan(theta) at the measuring height
    assert state.angular_velocity_rad_s[1] == pytest.approx(1.5 * 0.03 / (1.5 ** 2 + 0.015 ** 2), rel=1e-12)
    assert flap.state(5.0).angular_velocity_rad_s[1] == 0.0                 # held after the last sample
    assert flap.displacement_m(5.0) == -0.03


def test_the_measured_paddle_signal_of_a_flume_is_read_from_its_csv(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("Time [s],WM_Position,WP_1 [m]\n0.0,0.0,0.0\n0.005,0.001,0.0\n0.01,0.003,0.0\n")
    flap = FlapFromSeries.from_csv(path, (0.0, 0.0, 0.1), 1.5, "Time [s]", "WM_Position")
    assert flap.times_s.tolist() == [0.0, 0.005, 0.01] and flap.position_m.tolist() == [0.0, 0.001, 0.003]
    with pytest.raises(ConfigError, match="has no column 'Paddle'; its columns: Time \\[s\\], WM_Position"):
        FlapFromSeries.from_csv(path, (0.0, 0.0, 0.1), 1.5, "Time [s]", "Paddle")
    path.write_text("t,x\n0.0,0.0\n0.01,0.1\n0.01,0.2\n")
    with pytest.raises(ConfigError, match="times must rise: row 2"):
        FlapFromSeries.from_csv(path, (0.0, 0.0, 0.1), 1.5)
    with pytest.raises(ConfigError, match="cannot be read"):
        FlapFromSeries.from_csv(tmp_path / "none.csv", (0.0, 0.0, 0.1), 1.5)
    with pytest.raises(ConfigError, match="arm_m\\) must be positive"):
        FlapFromSeries((0.0, 0.0, 0.1), 0.0, np.array([0.0, 1.0]), np.array([0.0, 0.0]))


def test_a_flap_block_turns_about_its_hinge_and_pushes_the_water():
    """A 2D paddle block hinged at its foot, pushed by a signal to 4 cm at
    0.3 m above the hinge: its particles keep their distance to the hinge,
    those at the measuring height move by the signal, and the water in front
    of it moves with it."""
    dp = 0.01
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=dam_break_sound_speed(0.3))
    hinge = (0.0, 0.0, 0.0)
    flap = FlapFromSeries(hinge, 0.3, np.array([0.0, 0.2]), np.array([0.0, 0.04]))
    builder = CaseBuilder(p).add_fluid_block((0.03, 0, 0), (0.8, 0, 0.3)).add_tank((-0.1, 0, 0), (0.8, 0, 0.5))
    group = builder.add_boundary_block((-0.03, 0, 0.005), (0.0, 0, 0.45), motion=flap)
    simulation = Simulation(builder.build("flap"))
    state = simulation.state
    paddle = (state.kind == ParticleKind.MOVING_BOUNDARY) & (state.group == group)
    start = {int(i): state.position[k].copy() for k, i in zip(np.flatnonzero(paddle), state.identity[paddle])}
    summary = simulation.run(RunControl(end_time_s=0.2))
    assert summary.status == "completed"
    state = simulation.state
    paddle = (state.kind == ParticleKind.MOVING_BOUNDARY) & (state.group == group)
    now = {int(i): state.position[k] for k, i in zip(np.flatnonzero(paddle), state.identity[paddle])}
    angle = math.atan(0.04 / 0.3)
    for identity, r0 in start.items():
        r = now[identity]
        assert np.linalg.norm(r - hinge) == pytest.approx(np.linalg.norm(r0 - hinge), abs=1e-12)
        expected_x = r0[0] * math.cos(angle) + r0[2] * math.sin(angle)
        assert r[0] == pytest.approx(expected_x, abs=1e-12)
    fluid = state.fluid & (state.position[:, 0] < 0.15)
    assert state.velocity[fluid, 0].mean() > 0.05
