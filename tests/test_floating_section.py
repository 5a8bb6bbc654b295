"""The Sundsdal et al. (2025) floating section: the model and its rig as
built, the measured paddle and the steady window read from the data, the
first-harmonic fit, and the judge against the experiment."""
import math

import numpy as np
import pytest

from fsi.run.measurements import Recorder
from fsi.validation.floating_section import FloatingSectionDecay, SectionModel
from fsi.validation.floating_section_waves import (PROBES_M, RUNS, FloatingSectionWaves, Paddle, first_harmonic,
                                                   wrapped)

MODEL = SectionModel()


def test_the_section_as_built_has_the_experiments_hull_mass_and_rig_per_metre():
    from shapely.geometry import Polygon
    outline = Polygon(MODEL.outline_xz())
    corner = (1 - math.pi / 4) * MODEL.bilge_radius_m ** 2
    assert outline.area == pytest.approx(MODEL.beam_m * MODEL.depth_m - 2 * corner, rel=1e-3)
    assert outline.bounds == pytest.approx((-0.2, 0.0, 0.2, 0.256))
    # floating at its mass per metre: the displaced area below the draft is m / rho
    draft = MODEL.draft_m()
    below = outline.intersection(Polygon([(-1, 0), (1, 0), (1, draft), (-1, draft)]))
    assert below.area * 1000.0 == pytest.approx(46.8 / 0.586, rel=2e-3)
    assert 0.200 < draft < 0.205
    mass = MODEL.mass_properties((7.0, 0.8))
    assert mass.centre_of_mass_m.tolist() == pytest.approx([7.0, 0.0, 0.906])
    assert mass.inertia_kg_m2[1, 1] == pytest.approx(46.8 / 0.586 * (0.36 * 0.40) ** 2)
    rig = MODEL.rig()
    assert rig.stiffness_n_m.tolist() == pytest.approx([59.7 / 0.586, 0, 0])
    assert rig.damping_n_s_m.tolist() == pytest.approx([8.70 / 0.586, 0, 8.70 / 0.586])
    assert rig.carried_mass_kg.tolist() == pytest.approx([0.303 / 0.586, 0, 0])


def test_the_decay_tank_floats_the_section_at_its_draft_with_the_offset_asked():
    decay = FloatingSectionDecay()
    heave = decay.build_for(0.05, "heave")
    spec = heave.bodies[0]
    keel = spec.geometry.bounds[0][2]
    assert keel == pytest.approx(1.0 - MODEL.draft_m() + decay.config.heave_offset_m, abs=1e-9)
    assert spec.rig is not None and spec.mass.mass_kg == pytest.approx(46.8 / 0.586)
    roll = decay.build_for(0.05, "roll").bodies[0]
    # heeled 5 degrees about +y about its centre of mass: z turns towards x, so the +x bilge is the lowest point
    centre = roll.mass.centre_of_mass_m
    lowest = roll.geometry.vertices[np.argmin(roll.geometry.vertices[:, 2])]
    assert lowest[0] > centre[0] + 0.1
    assert np.linalg.norm(roll.geometry.centroid[[0, 2]] - spec.geometry.centroid[[0, 2]]) < 0.03
    with pytest.raises(Exception, match="heave, roll"):
        decay.build_for(0.05, "sway")


def test_the_paddle_and_the_window_are_read_from_the_data():
    run = RUNS[0]
    paddle = Paddle(run, lead_s=2.0)
    assert 13.0 < paddle.paddle_start_s < 15.0
    flap = paddle.flap()
    assert flap.times_s[0] >= 0.0 and flap.times_s[0] < 0.02
    assert abs(flap.displacement_m(0.5)) < 1e-4                # at rest before the paddle moves
    assert np.max(np.abs(flap.position_m)) == pytest.approx(0.0084, rel=0.05)
    case = FloatingSectionWaves()
    lower, upper = case.window_s(run, paddle)
    front = paddle.paddle_start_s + 7.0 / 0.904
    assert lower == pytest.approx(front + 5 * 1.158)
    assert upper == pytest.approx(min(front + 13.272, lower + 6 * 1.158))


def test_the_first_harmonic_fit_recovers_a_cosine_in_noise():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 10.0, 0.01)
    y = 0.3 + 0.02 * np.cos(2 * math.pi * t / 1.2 + 0.7) + 0.001 * rng.standard_normal(len(t))
    mean, amplitude, phase = first_harmonic(t, y, 1.2)
    assert mean == pytest.approx(0.3, abs=1e-4)
    assert amplitude == pytest.approx(0.02, rel=0.01)
    assert phase == pytest.approx(0.7, abs=0.01)
    assert wrapped(3 * math.pi) == pytest.approx(math.pi) or wrapped(3 * math.pi) == pytest.approx(-math.pi)


def recorder_from_the_experiment(case, run, scale=1.0, roll_scale=1.0):
    """A recorder that holds the experiment's own signals in run time (scaled)."""
    paddle = Paddle(run, case.config.lead_s)
    keep = paddle.time_s >= paddle.run_start_s
    recorder = Recorder(lambda simulation: {}, 0.01)
    columns = {**{f"{n}_m": f"{n} [m]" for n in PROBES_M}, "sway_m": "Sway [m]", "heave_m": "Heave [m]",
               "roll_rad": "Roll [rad]"}
    for i in np.flatnonzero(keep):
        row = {"time_s": paddle.time_s[i] - paddle.run_start_s}
        for ours, theirs in columns.items():
            factor = roll_scale if ours == "roll_rad" else scale
            row[ours] = factor * (paddle.data[i, paddle.names.index(theirs)] - paddle.rest_value(theirs))
        recorder.rows.append(row)
    return recorder


def test_the_judge_reads_the_experiment_as_itself_and_a_scaled_run_as_its_scale():
    case = FloatingSectionWaves()
    run = RUNS[1]
    same = case.compare(run, recorder_from_the_experiment(case, run))
    assert same["covered"]
    for key in ("wave_amplitude_error", "heave_amplitude_error", "roll_amplitude_error"):
        assert same[key] == pytest.approx(0.0, abs=1e-9)
    assert same["heave_phase_sim_rad"] == pytest.approx(same["heave_phase_exp_rad"])
    # the reflection array separates the paddle's wave (H / 2) from the section's reflection
    assert same["incident_amplitude_exp"] == pytest.approx(0.5 * run.wave_height_m, rel=0.15)
    assert 0.2 < same["reflection_exp"] < 1.0
    # the data's own check of the paddle signal against linear wavemaker theory (docs/validation.md)
    assert 1.6 < same["data_wave_over_linear_theory"] < 1.9
    scaled = case.compare(run, recorder_from_the_experiment(case, run, scale=1.1, roll_scale=0.7))
    assert scaled["wave_amplitude_error"] == pytest.approx(0.1, rel=1e-6)
    assert scaled["heave_amplitude_error"] == pytest.approx(0.1, rel=1e-6)
    assert scaled["roll_amplitude_error"] == pytest.approx(0.3, rel=1e-6)
    # a run cut before the window's end is not judged
    short = recorder_from_the_experiment(case, run)
    short.rows = short.rows[:len(short.rows) // 3]
    assert case.compare(run, short) == {"covered": False}


def test_the_section_heaves_with_a_long_wave_as_the_water_does():
    """A coarse flume (dp 50 mm, the draft 4 spacings), the section 2.5 m from
    a regular flap, a wave 18 times its beam (T = 2.5 s, H = 0.04 m): a long
    wave lifts a floating body with the water, so its first-harmonic heave is
    within 20 % of the wave's amplitude read 1.0 and 0.5 m before it
    (measured over 3.5-6 s: the wave 17.1 mm, the heave 18.9 mm; a body that
    lagged or stood still would read far less, one at heave resonance, 1.17 s,
    far more)."""
    from fsi.bodies.waves import FlapRegularWaves
    from fsi.run.measurements import SurfaceGauges
    from fsi.sph.neighbors import CellList
    from fsi.system import Simulation
    from fsi.validation.floating_section_waves import WaveRun, WavesConfig

    period, height, section = 2.5, 0.04, 2.5
    case = FloatingSectionWaves(WavesConfig(section_x_m=section, damping_start_m=4.0, damping_length_wavelengths=1.0))
    flap = FlapRegularWaves(wave_height_m=height, period_s=period, depth_m=1.0, hinge_m=(0.0, 0.0, 0.1),
                            ramp_s=period)
    simulation = Simulation(case.build_for(0.05, WaveRun("", period, height, 0.0, 0.0), paddle_motion=flap))
    gauges = SurfaceGauges("before", np.array([[section - 1.0, 0.0], [section - 0.5, 0.0]]), 0.0, 1.5)
    rest = simulation.coupling.states[0].position_m[2]
    times, water, heave = [], [], []
    while simulation.time_s < 6.0:
        simulation.step()
        if simulation.time_s >= 3.5 and (not times or simulation.time_s - times[-1] >= 0.02):
            cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m)
            water.append(gauges.sample(simulation, cells)["elevation_m"])
            heave.append(simulation.coupling.states[0].position_m[2] - rest)
            times.append(simulation.time_s)
    times, water = np.array(times), np.array(water)
    wave = np.mean([first_harmonic(times, water[:, j], period)[1] for j in range(2)])
    assert wave == pytest.approx(0.5 * height, rel=0.25)            # the flap made the wave asked
    assert first_harmonic(times, np.array(heave), period)[1] == pytest.approx(wave, rel=0.20)


def test_the_roll_read_from_a_quaternion_is_the_same_for_q_and_minus_q():
    from fsi.bodies.rotation import from_rotation_vector
    from fsi.validation.floating_section import turn_about_y_rad
    q = from_rotation_vector(np.array([0.0, 0.1, 0.0]))
    assert turn_about_y_rad(q) == pytest.approx(0.1)
    assert turn_about_y_rad(-q) == pytest.approx(0.1)           # a backend may give either sign
    assert turn_about_y_rad(from_rotation_vector(np.array([0.0, -0.2, 0.0]))) == pytest.approx(-0.2)
