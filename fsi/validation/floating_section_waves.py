"""The floating section of Sundsdal et al. (2025) in regular waves
(fsi.validation.floating_section has the model and its rig): the flume's flap
driven by the measured paddle stroke, the section free in sway, heave and
roll on its rig at 7.00 m, against the flume's wave probes and the
section's measured motion.

The flume (the data's experimental_setup.md and its flume figure): water
1.0 m deep; a flap hinged 0.1 m above the bottom at x = 0, driven by
`WM_Position`, its horizontal stroke 1.5 m above the hinge
(fsi.bodies.waves.FlapFromSeries); probes WP_1-WP_4 at 3.00, 4.95, 5.20 and
5.50 m, WP_6 at 8.50 m; the section at 7.00 m. Up to WP_6 the flume is the
experiment's. Past it, where the experiment has 2.4 m of water and a
2.3 m parabolic beach, a damping zone from `damping_start_m` over one and a
quarter wavelengths ends the flume (fsi validate wave_absorption2d: it
reflects about 5 %). Whether it changes what is measured is read, not
assumed: WP_6, between the section and the zone, against the experiment's.

The steady window (experimental_setup.md: after the five-period ramp,
before reflections): the paddle starts at t_p (the first sample 1 % of the
largest stroke off its rest), the wave front reaches the section at
t_p + 7.00 m / c_g, and
    window = [t_p + 7.00 / c_g + 5 T,  min(t_p + 7.00 / c_g + T_refl, start + judged_periods T)]
with c_g and T_refl (the time a wave takes from the section to the
wavemaker and back) from its table. Times are the data's: the run starts
`lead_s` before t_p.

Over that window each signal is fitted, least squares, by
y = a0 + A cos(omega t + phi), omega = 2 pi / T: the first-harmonic
amplitude A and phase phi, the mean a0. Then
    wave_amplitude_error   = |A_sim - A_exp| / A_exp at WP_4 (the probe before the section)
    heave_amplitude_error  = |A_sim - A_exp| / A_exp
    roll_amplitude_error   = |A_sim - A_exp| / A_exp
(WP_4 reads the incident wave and the section's reflection together, as
the experiment's does) and, reported: every probe's amplitude; the incident
and reflected waves from the reflection array WP_2-WP_4 (Mansard & Funke
1980 least squares, fsi.run.wave_separation); the motions' phases relative
to the incident wave's at the section's x (its phase at x = 0 less k 7.00 m),
sim and experiment; the mean sway drift (a0 less the rest position); and
the data's own check of the paddle signal, `data_wave_over_linear_theory`
(FloatingSectionWaves.data_wave_over_linear_theory).
Frames: sway along the flume (+x, away from the wavemaker), heave up;
roll about the experiment's x axis, which with its y along the flume and z
up (right-handed) is -y here, so roll = -(rotation about +y). The README's
known error: the markers' motions can be slightly out of phase with the
accelerometers, so phases are reported, not judged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from fsi.bodies.waves import FlapFromSeries, flap_height_to_stroke, wave_number
from fsi.build.boxes import whole_spacings
from fsi.build.case import Case, CaseBuilder
from fsi.run.measurements import SurfaceGauges
from fsi.run.runner import RunResult
from fsi.run.scene import RunRecord, Verdict
from fsi.run.wave_separation import harmonic_fit, incident_and_reflected_array
from fsi.sph.neighbors import CellList
from fsi.validation.common import PartRun, Recorder, ValidationCase, case_parameters, combined_result, reference_table
from fsi.validation.floating_section import (GRAVITY, SCHEME_DEFAULTS, SectionModel, add_section, turn_about_y_rad,
                                             wrapped)

PROBES_M = {"WP_1": 3.00, "WP_2": 4.95, "WP_3": 5.20, "WP_4": 5.50, "WP_6": 8.50}
INCIDENT_PROBE = "WP_4"
#: the flume's reflection array before the section (0.25 m and 0.30 m apart)
ARRAY_PROBES = ("WP_2", "WP_3", "WP_4")
SECTION_X_M = 7.00
HINGE_HEIGHT_M = 0.1
STROKE_ARM_M = 1.5


@dataclass(frozen=True)
class WaveRun:
    """One measured run: its file in fsi/validation/data and its wave from experimental_setup.md's table."""
    data_file: str
    period_s: float
    wave_height_m: float
    group_velocity_m_s: float
    reflection_time_s: float

    @property
    def label(self) -> str:
        return f"T{self.period_s:g}"


def _wavelength(period_s: float, depth_m: float) -> float:
    return 2 * math.pi / wave_number(period_s, depth_m, GRAVITY)


#: the file name 3PPH_Rep: PP the wave index, H = 1 for 0.024 m, 2 for 0.04 m (the data's README)
RUNS = (WaveRun("sundsdal2025_3061_1.csv", 1.158, 0.024, 0.904, 13.272),
        WaveRun("sundsdal2025_3102_1.csv", 0.897, 0.04, 0.700, 17.134),
        WaveRun("sundsdal2025_3142_1.csv", 0.634, 0.04, 0.495, 24.231))


@dataclass(frozen=True)
class WavesConfig:
    model: SectionModel = SectionModel()
    runs: tuple = RUNS
    water_depth_m: float = 1.0
    damping_start_m: float = 9.0
    damping_length_wavelengths: float = 1.25
    #: [s] the run starts this long before the paddle moves: the section settles onto the SPH's
    #: equilibrium (about 2 mm deeper at dp 20 mm) in about two heave periods
    lead_s: float = 2.0
    ramp_periods: float = 5.0
    judged_periods: float = 6.0
    artificial_viscosity_alpha: float = 0.01
    sound_speed_over_wave_speed: float = 10.0
    sample_interval_s: float = 0.01
    #: [m] from the flap; the experiment's (coarse tests put it nearer the paddle)
    section_x_m: float = SECTION_X_M


class Paddle:
    """The measured paddle of one run, in run time (0 = lead_s before it moves)."""

    def __init__(self, run: WaveRun, lead_s: float):
        names, data = reference_table(run.data_file)
        self.names = names
        self.data = data
        self.time_s = data[:, 0]
        stroke = data[:, names.index("WM_Position")]
        largest = np.max(np.abs(stroke - stroke[0]))
        moving = np.flatnonzero(np.abs(stroke - stroke[0]) > 0.01 * largest)
        #: s, data time: the paddle's start, and the run's start
        self.paddle_start_s = float(self.time_s[moving[0]])
        self.run_start_s = self.paddle_start_s - lead_s
        rest = stroke[self.time_s < self.paddle_start_s].mean()
        self.stroke_m = stroke - rest

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.names.index(name)]

    def rest_value(self, name: str) -> float:
        """A signal's mean before the paddle starts (its zero)."""
        return float(self.column(name)[self.time_s < self.paddle_start_s].mean())

    def flap(self) -> FlapFromSeries:
        keep = self.time_s >= self.run_start_s
        return FlapFromSeries((0.0, 0.0, HINGE_HEIGHT_M), STROKE_ARM_M, self.time_s[keep] - self.run_start_s,
                              self.stroke_m[keep])


@lru_cache(maxsize=8)
def measured_paddle(run: WaveRun, lead_s: float) -> Paddle:
    """A run's Paddle, its data file read once (the judge, the window, the
    build and the plot each ask for it)."""
    return Paddle(run, lead_s)


def first_harmonic(t: np.ndarray, y: np.ndarray, period_s: float) -> tuple[float, float, float]:
    """(mean, amplitude A, phase phi [rad]) of the least-squares y = a0 + A cos(omega t + phi)."""
    mean, amplitude = harmonic_fit(t, y, 2 * math.pi / period_s)
    return mean, float(abs(amplitude)), float(np.angle(amplitude))


class FloatingSectionWaves(ValidationCase):
    name = "floating_section_waves"
    dim = 2
    description = ("Sundsdal et al. (2025) ship section on its rig in regular waves (T 1.158 s H 0.024 m; 0.897 "
                   "and 0.634 s, H 0.04 m), the flap driven by the measured stroke: probes, sway, heave, roll")
    not_one_run = ("floating_section_waves is three runs (one per wave period, each against its own experiment), "
                   "not one run: fsi validate floating_section_waves runs them (--part T1.158|T0.897|T0.634, one)")

    def __init__(self, config: WavesConfig = WavesConfig(), **scheme):
        self.config = config
        self.scheme = {**SCHEME_DEFAULTS, **scheme}

    def default_dp(self) -> float:
        return 0.02

    def window_s(self, run: WaveRun, paddle: Paddle) -> tuple[float, float]:
        """The judged window in data time (module docstring)."""
        c = self.config
        front = paddle.paddle_start_s + SECTION_X_M / run.group_velocity_m_s
        start = front + c.ramp_periods * run.period_s
        return start, min(front + run.reflection_time_s, start + c.judged_periods * run.period_s)

    def data_wave_over_linear_theory(self, run: WaveRun, incident_amplitude_m: float) -> float:
        """The data's own check: the incident wave's amplitude that the
        reflection array measured over the window (compare's), over the one
        linear wavemaker theory (fsi.bodies.waves.flap_height_to_stroke) gives for the measured
        stroke, read as the displacement STROKE_ARM_M above the hinge (the
        set-up's statement) and scaled to the still water level. About 1 for
        a set-up as stated; SPH on a fine lattice would read about the
        theory's."""
        c = self.config
        paddle = measured_paddle(run, c.lead_s)
        lower, upper = self.window_s(run, paddle)
        k = wave_number(run.period_s, c.water_depth_m, GRAVITY)
        # the paddle's motion that made the waves in the window: the window less the travel to the array
        travel = PROBES_M[INCIDENT_PROBE] / run.group_velocity_m_s
        moving = (paddle.time_s >= lower - travel) & (paddle.time_s <= upper - travel)
        stroke_at_level = 2 * first_harmonic(paddle.time_s[moving], paddle.stroke_m[moving], run.period_s)[1] \
            * (c.water_depth_m - HINGE_HEIGHT_M) / STROKE_ARM_M
        theory = flap_height_to_stroke(k, c.water_depth_m, HINGE_HEIGHT_M) * stroke_at_level
        return float(2 * incident_amplitude_m / theory)

    def flume_end_m(self, run: WaveRun) -> float:
        c = self.config
        return c.damping_start_m + c.damping_length_wavelengths * _wavelength(run.period_s, c.water_depth_m)

    def build_for(self, dp: float, run: WaveRun, paddle_motion=None) -> Case:
        """The flume for one run; paddle_motion replaces the measured paddle (tests: a regular flap)."""
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp,
            sound_speed_m_s=c.sound_speed_over_wave_speed * math.sqrt(GRAVITY * (c.water_depth_m + dp)),
            artificial_viscosity_alpha=c.artificial_viscosity_alpha, gravity_m_s2=(0.0, 0.0, -GRAVITY))
        builder = CaseBuilder(parameters)
        layers = parameters.wall_layers
        depth = whole_spacings(c.water_depth_m, dp)
        end = whole_spacings(self.flume_end_m(run), dp)
        top = whole_spacings(depth + 0.4, dp)
        paddle = -layers * dp
        builder.add_tank((paddle - 3 * dp, 0, 0), (end, 0, top))
        builder.add_fluid_block((0, 0, 0), (end, 0, depth))
        motion = paddle_motion if paddle_motion is not None else measured_paddle(run, c.lead_s).flap()
        hinge = whole_spacings(HINGE_HEIGHT_M, dp)
        # water on the +x side only: the mDBC ghosts of all their layers mirror into it
        builder.add_boundary_block((paddle, 0, 0), (0, 0, hinge), name="flap foot", wet_faces=("+x",))
        builder.add_boundary_block((paddle, 0, hinge), (0, 0, top), motion=motion, name="flap", wet_faces=("+x",))
        builder.add_damping_zone((c.damping_start_m, 0, 0), (end, 0, 0))
        add_section(builder, c.model, c.section_x_m, depth)
        return builder.build(f"{self.name}_{run.label}")

    def build(self, dp: float) -> Case:
        return self.build_for(dp, self.config.runs[0])

    def recorder_for(self, case: Case) -> Recorder:
        c = self.config
        depth = whole_spacings(c.water_depth_m, case.parameters.particle_spacing_m)
        names = list(PROBES_M)
        gauges = SurfaceGauges("probes", np.array([[PROBES_M[n], 0.0] for n in names]), 0.0, depth + 0.4)
        start = case.bodies[0].initial_state.position_m

        def measure(simulation):
            cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m)
            elevation = gauges.sample(simulation, cells)["elevation_m"] - depth
            body = simulation.coupling.states[0]
            row = {f"{n}_m": float(e) for n, e in zip(names, elevation)}
            row.update({"sway_m": float(body.position_m[0] - start[0]), "heave_m": float(body.position_m[2] - start[2]),
                        "roll_rad": -turn_about_y_rad(body.orientation_wxyz)})
            return row
        return Recorder(measure, interval_s=c.sample_interval_s)

    def end_time_for(self, run: WaveRun) -> float:
        paddle = measured_paddle(run, self.config.lead_s)
        return self.window_s(run, paddle)[1] - paddle.run_start_s + 0.05

    def compare(self, run: WaveRun, recorder: Recorder) -> dict:
        """The run against its experiment over the steady window: the metrics of one wave period."""
        paddle = measured_paddle(run, self.config.lead_s)
        lower, upper = self.window_s(run, paddle)
        t_sim = recorder.column("time_s") + paddle.run_start_s
        in_sim = (t_sim >= lower) & (t_sim <= upper)
        in_exp = (paddle.time_s >= lower) & (paddle.time_s <= upper)
        if t_sim[-1] < upper - 0.5 * run.period_s:
            return {"covered": False}
        fits = {}
        pairs = {**{f"{n}_m": f"{n} [m]" for n in PROBES_M}, "sway_m": "Sway [m]", "heave_m": "Heave [m]",
                 "roll_rad": "Roll [rad]"}
        for simulated, measured in pairs.items():
            exp = paddle.column(measured) - paddle.rest_value(measured)
            fits[simulated] = (first_harmonic(t_sim[in_sim], recorder.column(simulated)[in_sim], run.period_s),
                               first_harmonic(paddle.time_s[in_exp], exp[in_exp], run.period_s))
        # the incident and reflected waves from the reflection array, their phase at the section
        k = wave_number(run.period_s, self.config.water_depth_m, GRAVITY)
        omega = 2 * math.pi / run.period_s
        positions = np.array([PROBES_M[n] for n in ARRAY_PROBES])
        simulated = np.array([recorder.column(f"{n}_m")[in_sim] for n in ARRAY_PROBES])
        measured = np.array([(paddle.column(f"{n} [m]") - paddle.rest_value(f"{n} [m]"))[in_exp] for n in ARRAY_PROBES])
        waves = {"sim": incident_and_reflected_array(t_sim[in_sim], simulated, omega, k, positions),
                 "exp": incident_and_reflected_array(paddle.time_s[in_exp], measured, omega, k, positions)}
        result = {"covered": True, "window_s": (lower - paddle.run_start_s, upper - paddle.run_start_s)}
        incident_phase = {}
        for who, (incident, reflected) in waves.items():
            result[f"incident_amplitude_{who}"] = abs(incident)
            result[f"reflection_{who}"] = abs(reflected) / abs(incident)
            incident_phase[who] = math.atan2(incident.imag, incident.real) - k * SECTION_X_M
        for name, (sim, exp) in fits.items():
            key = name[:-2] if name.endswith("_m") else name[:-4]
            result[f"{key}_amplitude_sim"] = sim[1]
            result[f"{key}_amplitude_exp"] = exp[1]
            if name in ("sway_m", "heave_m", "roll_rad"):
                result[f"{key}_phase_sim_rad"] = wrapped(sim[2] - incident_phase["sim"])
                result[f"{key}_phase_exp_rad"] = wrapped(exp[2] - incident_phase["exp"])
        result["data_wave_over_linear_theory"] = self.data_wave_over_linear_theory(run, abs(waves["exp"][0]))
        result["sway_drift_sim_m"] = fits["sway_m"][0][0]
        result["sway_drift_exp_m"] = fits["sway_m"][1][0]
        for key in ("heave", "roll"):
            result[f"{key}_amplitude_error"] = abs(result[f"{key}_amplitude_sim"] / result[f"{key}_amplitude_exp"] - 1)
        result["wave_amplitude_error"] = abs(result[f"{INCIDENT_PROBE}_amplitude_sim"]
                                             / result[f"{INCIDENT_PROBE}_amplitude_exp"] - 1)
        return result

    @property
    def parts(self) -> tuple[str, ...]:
        return tuple(run.label for run in self.config.runs)

    def run(self, dp=None, end_time_s=None, progress=False, plot_path=None, adapter=None,
            parts: tuple[str, ...] | None = None) -> RunResult:
        """One run per wave period (those labelled in `parts`, default all); the result combines them."""
        dp = dp if dp is not None else self.default_dp()
        chosen = [run for run in self.config.runs if parts is None or run.label in parts]
        runs = {}
        for run in chosen:
            sub = self.period_run(run)
            runs[run.label] = (sub, sub.run(dp=dp, end_time_s=end_time_s, progress=progress, adapter=adapter))
        metrics, passed = {}, True
        for (label, (sub, result)), run in zip(runs.items(), chosen):
            comparison = self.compare(run, sub.last_recorder)
            if not comparison["covered"]:
                passed = False
                metrics[f"{label}_covered"] = False
                continue
            for key, value in comparison.items():
                if key != "covered":
                    metrics[f"{label}_{key}"] = value
            passed &= (comparison["wave_amplitude_error"] <= 0.10 and comparison["heave_amplitude_error"] <= 0.15
                       and comparison["roll_amplitude_error"] <= 0.20 and result.status == "completed")
        for kind in ("wave", "heave", "roll"):
            values = [metrics[k] for k in metrics if k.endswith(f"_{kind}_amplitude_error")]
            metrics[f"{kind}_amplitude_error"] = max(values) if values else float("nan")
        if plot_path is not None:
            self.plot_runs(dict(zip(runs, zip((sub for sub, _ in runs.values()), chosen))), Path(plot_path), dp,
                           adapter)
        return combined_result(
            self.name, [r for _, r in runs.values()], dp, 2, metrics,
            {"wave_amplitude_error": f"<= 0.10 at {INCIDENT_PROBE}, worst period",
             "heave_amplitude_error": "<= 0.15, worst period", "roll_amplitude_error": "<= 0.20, worst period"},
            passed, {label: {"particles": r.particles, "steps": r.steps, "wall_s": r.wall_s}
                     for label, (_, r) in runs.items()})

    def period_run(self, run: WaveRun) -> PartRun:
        """One wave period as a run of its own."""
        def judge(record: RunRecord) -> Verdict:
            comparison = self.compare(run, record.recorder)
            if not comparison["covered"]:
                return Verdict({"covered": False}, {}, False)
            metrics = {k: v for k, v in comparison.items() if k.endswith("_error")}
            return Verdict(metrics, {}, metrics["wave_amplitude_error"] <= 0.10
                           and metrics["heave_amplitude_error"] <= 0.15 and metrics["roll_amplitude_error"] <= 0.20)
        return PartRun(f"{self.name}_{run.label}", 2, lambda dp: self.build_for(dp, run), self.end_time_for(run),
                       self.recorder_for, judge)

    def plot_runs(self, runs: dict, path: Path, dp: float, adapter: str | None = None) -> None:
        """runs: label -> (a part's PartRun, after its run; its WaveRun)."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        rows = [*(f"{n}_m" for n in PROBES_M), "sway_m", "heave_m", "roll_rad"]
        measured = {**{f"{n}_m": f"{n} [m]" for n in PROBES_M}, "sway_m": "Sway [m]", "heave_m": "Heave [m]",
                    "roll_rad": "Roll [rad]"}
        figure, axes = plt.subplots(len(rows), len(runs), figsize=(5 * len(runs), 1.6 * len(rows)), squeeze=False,
                                    sharex="col")
        for j, (label, (sub, run)) in enumerate(runs.items()):
            paddle = measured_paddle(run, self.config.lead_s)
            lower, upper = self.window_s(run, paddle)
            t_sim = sub.last_recorder.column("time_s") + paddle.run_start_s
            shown = (paddle.time_s >= paddle.run_start_s) & (paddle.time_s <= t_sim[-1])
            for i, row in enumerate(rows):
                axis = axes[i, j]
                scale, unit = (180 / math.pi, "deg") if row == "roll_rad" else (1000.0, "mm")
                exp = paddle.column(measured[row]) - paddle.rest_value(measured[row])
                axis.plot(paddle.time_s[shown], exp[shown] * scale, "k", lw=0.7, label="experiment")
                axis.plot(t_sim, sub.last_recorder.column(row) * scale, "C0", lw=0.8, label="fsi")
                axis.axvspan(lower, upper, color="C1", alpha=0.12)
                axis.set_ylabel(f"{row.rsplit('_', 1)[0]} [{unit}]", fontsize=8)
                axis.grid(alpha=0.3)
            axes[0, j].set_title(f"T = {run.period_s} s, H = {run.wave_height_m} m, dp = {dp * 1000:g} mm, "
                                 f"{adapter or 'builtin'}",
                                 fontsize=9)
            axes[-1, j].set_xlabel("t [s] (the data's clock; shaded: judged window)")
        axes[0, 0].legend(fontsize=7)
        figure.tight_layout()
        figure.savefig(path, dpi=110)
        plt.close(figure)
