"""Regular waves in a flume that ends in a damping zone (Altomare et al.
2017, fsi.sph.terms.damping), against the same flume closed by a wall: the
reflection coefficient by the two-gauge method of Goda & Suzuki (1976).

A piston (Biesel's transfer function, fsi.bodies.waves) makes waves of
height H and period T in water of depth d. Two gauges a quarter wavelength
apart (kΔx = π/2, far from the method's singular spacings kΔx = nπ) stand
between the paddle and the zone. At the wave frequency ω each gauge's
elevation is fitted as Re(Z_j e^{iωt}) over the judged window; with
Z_j = a_I e^{-ikx_j} + a_R e^{ikx_j} the two gauges give the incident and
reflected amplitudes and reflection = |a_R| / |a_I|.

The judged window begins once the wave reflected at the end of the closed
flume has come back past the gauges at the group velocity, and ends before
that wave, re-reflected by the paddle (which has no active absorption),
returns to them. The damped flume: reflection <= 0.10; the closed flume's
figure is reported beside it (near 1 for a wall).

Active absorption (fsi.bodies.absorption.AbsorbingPiston, Schäffer & Klopman
2000) is judged in the closed flume, run with the plain piston and with the
absorbing one, by a second pair of gauges a quarter wavelength apart near
the paddle, over a window in which the wall's reflected train, whole, has
reached the paddle and whatever the paddle sent out again has passed both
gauges whole. There the +x wave is the paddle's own plus what it
re-reflected; the damped flume's +x wave at the same gauges and time is the
paddle's own alone (same motion, same path, nothing came back to it). So
paddle_reflection = |a_I - a_I,damped| / |a_R|, the paddle's reflection
coefficient, <= 0.10 with the absorbing paddle; the plain one's (near 1 for
a paddle that reflects all) is reported beside it. Measured near the paddle,
the re-reflected wave travels about a metre, not twice the flume, before it
is read: the waves lose height on the way, and the incident wave is not
steady by itself (in the damped flume it changed by 18 % of its amplitude
between the two windows at the far gauges).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.bodies.absorption import AbsorbingPiston
from fsi.bodies.waves import PistonRegularWaves, wave_number
from fsi.build.boxes import whole_spacings
from fsi.build.case import Case, CaseBuilder
from fsi.config import GuardLimits
from fsi.run.measurements import SurfaceGauges
from fsi.run.runner import RunResult, run_scene
from fsi.run.wave_separation import incident_and_reflected
from fsi.run.scene import Scene
from fsi.sph.neighbors import CellList
from fsi.validation.common import Recorder, ValidationCase, case_parameters

REFLECTION_TOLERANCE = 0.10
GRAVITY = 9.81


@dataclass(frozen=True)
class WaveAbsorptionConfig:
    depth_m: float = 0.15
    wave_height_m: float = 0.03
    period_s: float = 1.0
    #: the first gauge; the second a quarter wavelength further. Far enough from the paddle that the
    #: wall's reflection, ramped up as the incident waves were, is whole at the gauges for a period
    #: before the paddle re-reflects it
    gauge_x_m: float = 2.6
    #: the first of the paddle's pair (the second a quarter wavelength further): past its evanescent
    #: modes (several depths) and close enough that what it re-reflects is read before the wall's
    #: second reflection comes back
    paddle_gauge_x_m: float = 0.6
    damping_start_m: float = 3.5         # the zone's start; full damping one wavelength further
    overlimit_wavelengths: float = 0.5   # full damping on past its end, to the flume's end wall
    reduction_per_s: float = 10.0        # beta (DualSPHysics's default)
    particles_in_depth: int = 12
    sound_speed_over_wave_speed: float = 10.0     # c0 / sqrt(g d): Mach number of the orbital velocity 0.02
    sample_interval_s: float = 0.02
    #: Monaghan's alpha: at 0.1 (the solver's default) the waves lost 42 % of their height by the gauges
    artificial_viscosity_alpha: float = 0.01

    @property
    def wave_number_m(self) -> float:
        return wave_number(self.period_s, self.depth_m, GRAVITY)

    @property
    def wavelength_m(self) -> float:
        return 2 * math.pi / self.wave_number_m

    @property
    def group_velocity_m_s(self) -> float:
        kd = self.wave_number_m * self.depth_m
        return 0.5 * (1 + 2 * kd / math.sinh(2 * kd)) * self.wavelength_m / self.period_s

    @property
    def flume_end_m(self) -> float:
        return self.damping_start_m + (1.0 + self.overlimit_wavelengths) * self.wavelength_m


class WaveAbsorption2D(ValidationCase):
    name = "wave_absorption2d"
    dims = (2,)
    description = ("regular waves into a damping zone (Altomare et al. 2017), into a wall, and into a wall with "
                   "an absorbing piston (Schaffer & Klopman 2000): two-gauge reflection")
    not_one_run = ("wave_absorption2d compares three runs (the flume with its damping zone, closed by a wall, and "
                   "closed with an absorbing piston), not one run: fsi validate wave_absorption2d runs and compares "
                   "them")

    def __init__(self, config: WaveAbsorptionConfig = WaveAbsorptionConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        return self.config.depth_m / self.config.particles_in_depth

    def gauges_m(self) -> tuple[float, float]:
        return self.config.gauge_x_m, self.config.gauge_x_m + 0.25 * self.config.wavelength_m

    def paddle_gauges_m(self) -> tuple[float, float]:
        return self.config.paddle_gauge_x_m, self.config.paddle_gauge_x_m + 0.25 * self.config.wavelength_m

    def window_s(self) -> tuple[float, float]:
        """From the wall's reflection, whole (past the paddle's two-period
        ramp, twice: the reflected train ramps up as the incident one did),
        back past the second gauge, to its re-reflection from the paddle
        reaching the first, at the group velocity."""
        c = self.config
        ramp = 2 * c.period_s
        end = c.flume_end_m
        first, second = self.gauges_m()
        start = 2 * ramp + (2 * end - second) / c.group_velocity_m_s
        stop = (2 * end + first) / c.group_velocity_m_s
        return start, max(stop, start + c.period_s)

    def paddle_window_s(self) -> tuple[float, float]:
        """From the paddle's re-reflection of the wall's reflected train,
        whole (past two ramps), passing the paddle's second gauge, for two
        periods; the wall's second reflection comes back to the gauges much
        later."""
        c = self.config
        ramp = 2 * c.period_s
        start = 2 * ramp + (2 * c.flume_end_m + self.paddle_gauges_m()[1]) / c.group_velocity_m_s
        return start, start + 2 * c.period_s

    def end_time_s(self) -> float:
        return max(self.window_s()[1], self.paddle_window_s()[1])

    def build(self, dp: float, damped: bool = True, absorbing: bool = False) -> Case:
        c = self.config
        parameters = case_parameters(self.scheme, dim=2, particle_spacing_m=dp,
                                     sound_speed_m_s=c.sound_speed_over_wave_speed * math.sqrt(GRAVITY * c.depth_m),
                                     artificial_viscosity_alpha=c.artificial_viscosity_alpha)
        piston = PistonRegularWaves(c.wave_height_m, c.period_s, c.depth_m)
        layers = parameters.wall_layers
        back = -layers * dp - whole_spacings(0.5 * piston.stroke_m + dp, dp)      # room for the backstroke
        end = whole_spacings(c.flume_end_m, dp)
        top = whole_spacings(2.5 * c.depth_m, dp)
        builder = CaseBuilder(parameters)
        builder.add_tank((back - dp, 0, 0), (end, 0, top))
        builder.add_fluid_block((0, 0, 0), (end, 0, c.depth_m))
        # read two spacings in front of the face: read at half the depth, the incident wave changed
        # between the windows by 0.15 of its amplitude against 0.10 (the absorber's near field is
        # in its measured transfer function either way; further off, the delay is longer)
        motion = AbsorbingPiston(piston, gauge_offset_m=2 * dp) if absorbing else piston
        builder.add_boundary_block((-layers * dp, 0, 0), (0, 0, top), motion=motion, name="paddle",
                                   wet_faces=("+x",))
        if damped:
            full = c.damping_start_m + c.wavelength_m
            builder.add_damping_zone((c.damping_start_m, 0, 0), (full, 0, 0), overlimit_m=end - full + dp,
                                     reduction_per_s=c.reduction_per_s)
        kind = "damped" if damped else "closed_absorbing" if absorbing else "closed"
        return builder.build(f"{self.name}_{kind}")

    def _gauge_recorder(self, case: Case) -> Recorder:
        top = 3.0 * self.config.depth_m
        columns = [[x, 0.0] for x in (*self.gauges_m(), *self.paddle_gauges_m())]
        gauges = SurfaceGauges("gauges", np.array(columns), 0.0, top)

        def measure(simulation):
            cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m)
            elevation = gauges.sample(simulation, cells)["elevation_m"] - self.config.depth_m
            return {"eta_1_m": float(elevation[0]), "eta_2_m": float(elevation[1]),
                    "eta_paddle_1_m": float(elevation[2]), "eta_paddle_2_m": float(elevation[3])}

        return Recorder(measure, self.config.sample_interval_s)

    def recorder(self, case: Case) -> Recorder:
        return self._gauge_recorder(case)

    def _one(self, dp: float, damped: bool, end_time_s: float, progress: bool, absorbing: bool = False):
        case = self.build(dp, damped, absorbing)
        recorder = self._gauge_recorder(case)
        scene = Scene(name=case.name, case=case, config=self.config, end_time_s=end_time_s, output_interval_s=None,
                      sample_interval_s=math.inf, guards=GuardLimits(), recorder=recorder)
        return run_scene(scene, progress=progress), recorder

    def amplitudes(self, recorder: Recorder, window_s: tuple[float, float], at_paddle: bool = False
                   ) -> tuple[complex, complex]:
        """(a_I, a_R) over a window by the far pair of gauges or the paddle's;
        a run cut shorter than it: its last period."""
        c = self.config
        t = recorder.column("time_s")
        window = (t >= window_s[0]) & (t <= window_s[1])
        if window.sum() < 4:
            window = t >= t[-1] - c.period_s
        (x_1, x_2), (first, second) = ((self.paddle_gauges_m(), ("eta_paddle_1_m", "eta_paddle_2_m")) if at_paddle
                                       else (self.gauges_m(), ("eta_1_m", "eta_2_m")))
        return incident_and_reflected(t[window], recorder.column(first)[window], recorder.column(second)[window],
                                      2 * math.pi / c.period_s, c.wave_number_m, x_1, x_2)

    def reflection(self, recorder: Recorder) -> tuple[float, float, float]:
        incident, reflected = self.amplitudes(recorder, self.window_s())
        return abs(reflected) / abs(incident), abs(incident), abs(reflected)

    def paddle_reflection(self, recorder: Recorder, damped: Recorder) -> float:
        """What the paddle of the closed run `recorder` re-reflected, over
        what came back to it (module docstring); `damped`: the damped run."""
        incident, reflected = self.amplitudes(recorder, self.paddle_window_s(), at_paddle=True)
        undisturbed, _ = self.amplitudes(damped, self.paddle_window_s(), at_paddle=True)
        return abs(incident - undisturbed) / abs(reflected)

    def run(self, dp=None, end_time_s=None, progress=False, plot_path=None, adapter=None) -> RunResult:
        c = self.config
        dp = dp if dp is not None else self.default_dp()
        end = end_time_s or self.end_time_s()
        damped, damped_gauges = self._one(dp, True, end, progress)
        closed, closed_gauges = self._one(dp, False, end, progress)
        active, active_gauges = self._one(dp, False, end, progress, absorbing=True)
        reflection, incident, reflected = self.reflection(damped_gauges)
        closed_reflection, closed_incident, _ = self.reflection(closed_gauges)
        metrics = {"reflection": reflection, "reflection_closed": closed_reflection,
                   "paddle_reflection": self.paddle_reflection(active_gauges, damped_gauges),
                   "paddle_reflection_passive": self.paddle_reflection(closed_gauges, damped_gauges),
                   "incident_height_m": 2 * incident, "incident_height_closed_m": 2 * closed_incident,
                   "incident_height_error": abs(2 * incident - c.wave_height_m) / c.wave_height_m,
                   "window_s": list(self.window_s()), "paddle_window_s": list(self.paddle_window_s())}
        metrics["paddle_reflection_ratio"] = metrics["paddle_reflection"] / metrics["paddle_reflection_passive"]
        if plot_path is not None:
            self._plot(damped_gauges, closed_gauges, active_gauges, Path(plot_path))
        runs = (damped, closed, active)
        status = "completed" if all(r.status == "completed" for r in runs) else \
            "; ".join(r.status for r in runs if r.status != "completed")
        return RunResult(
            name=self.name, status=status, particles=damped.particles, steps=sum(r.steps for r in runs),
            sim_time_s=end, wall_s=sum(r.wall_s for r in runs), dp=dp, dim=2, metrics=metrics,
            removed_fluid=sum(r.removed_fluid for r in runs), excluded_fluid=sum(r.excluded_fluid for r in runs),
            leaked_fluid=sum(r.leaked_fluid for r in runs),
            reference={"reflection": f"<= {REFLECTION_TOLERANCE} (Goda & Suzuki 1976, the damped flume)",
                       "reflection_closed": "reported: the flume closed by a wall",
                       "paddle_reflection": f"<= {REFLECTION_TOLERANCE} (the absorbing piston's, by the gauges "
                                            "near it)",
                       "paddle_reflection_passive": "reported: the plain piston, which reflects all, by the same "
                                                    "gauges"},
            passed=(status == "completed" and reflection <= REFLECTION_TOLERANCE
                    and metrics["paddle_reflection"] <= REFLECTION_TOLERANCE
                    and end >= self.end_time_s() - 1e-9),
            notes={"damped_wall_s": damped.wall_s, "closed_wall_s": closed.wall_s, "active_wall_s": active.wall_s})

    def _plot(self, damped: Recorder, closed: Recorder, active: Recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        figure, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
        for axis, recorder, title in ((axes[0], damped, "damping zone"), (axes[1], closed, "closed by a wall"),
                                      (axes[2], active, "closed by a wall, absorbing piston")):
            t = recorder.column("time_s")
            axis.plot(t, recorder.column("eta_1_m"), label=f"gauge 1 ({self.gauges_m()[0]:.2f} m)")
            axis.plot(t, recorder.column("eta_2_m"), label="gauge 2 (L/4 further)")
            axis.plot(t, recorder.column("eta_paddle_1_m"), lw=0.8,
                      label=f"paddle's first gauge ({self.paddle_gauges_m()[0]:.2f} m)")
            for start, stop in (self.window_s(), self.paddle_window_s()):
                axis.axvspan(start, stop, color="0.9")
            axis.set(ylabel="elevation [m]", title=f"{self.name}: {title}")
            axis.grid(alpha=0.3)
            axis.legend(loc="upper left")
        axes[2].set(xlabel="t [s] (judged: shaded)")
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
