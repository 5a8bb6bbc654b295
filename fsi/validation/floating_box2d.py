"""A 2D box of relative density 0.5 released in still water, free in heave
only (the draft is the question; a face-up box of this density is only
stable for width > 1.22 height, and locking rotation removes the doubt).

It starts with a draft of `release_draft_fraction` x its height and heaves
about its equilibrium until radiation and viscosity damp it out.

draft_error       = |draft_sim - (rho_body / rho_water) H| / ((rho_body / rho_water) H),
                    draft_sim = mean water level - mean box bottom over the last
                    `judge_window_s`; the water level is read halfway between
                    the box and each side wall, the mean of five wave gauges a
                    spacing apart (fsi.run.measurements.SurfaceGauges: where the
                    fluid's kernel fraction falls to one half). The highest
                    particle + dp/2 read 0.75 mm (0.075 dp) high once the
                    surface particles had stirred.
heave_period_s    = mean spacing of successive downward crossings of the mean
                    position, against the linear potential-flow period of the
                    box in this tank (fsi.validation.potential_flow): the tank's water
                    moves with the box, and a release excites two modes about
                    equally (0.956 s and 0.674 s at the defaults); the
                    reference is the one excited most. Reported, not judged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.bodies.types import DegreesOfFreedom
from fsi.build.case import Case, CaseBuilder
from fsi.build.geometry import box_prism
from fsi.run.measurements import SurfaceGauges
from fsi.sph.neighbors import CellList
from fsi.validation.potential_flow import FloatingBox, Tank, TankModes, tank_modes
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import Recorder, ValidationCase, case_parameters


@dataclass(frozen=True)
class FloatingBox2DConfig:
    box_width_m: float = 0.2              # B (x)
    box_height_m: float = 0.1             # H (z)
    box_density_kg_m3: float = 500.0
    water_depth_m: float = 0.25           # still-water depth before the box goes in
    tank_length_m: float = 1.2
    release_draft_fraction: float = 0.4   # starting draft / H (equilibrium 0.5)
    viscosity_alpha: float = 0.1
    gravity_m_s2: float = 9.81
    end_time_s: float = 4.0
    judge_window_s: float = 1.5


class FloatingBox2D(ValidationCase):
    name = "floating_box2d"
    dim = 2
    description = "2D box of density 500 kg/m^3 released in still water: equilibrium draft and heave period"

    def __init__(self, config: FloatingBox2DConfig = FloatingBox2DConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        # H/10 meets the draft target (draft_error 0.0017 after 4 s) in about
        # 3 minutes on 2 cores; the draft of a flat-bottomed box is not
        # sensitive to dp because its DBC surfaces lie on the lattice
        return self.config.box_height_m / 10

    def build(self, dp: float) -> Case:
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp,
            # still water: 10 x the long-wave speed sqrt(g d) bounds any flow
            sound_speed_m_s=10 * math.sqrt(2 * c.gravity_m_s2 * c.water_depth_m),
            artificial_viscosity_alpha=c.viscosity_alpha,
            gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
        builder = CaseBuilder(parameters)
        depth = self._water_depth_m(dp)
        builder.add_fluid_block((0, 0, 0), (c.tank_length_m, 0, depth))
        builder.add_tank((0, 0, 0), (c.tank_length_m, 0, depth + 2 * c.box_height_m))
        bottom = depth - c.release_draft_fraction * c.box_height_m
        centre = (0.5 * c.tank_length_m, 0.0, bottom + 0.5 * c.box_height_m)
        builder.add_body("box", box_prism(c.box_width_m, c.box_height_m, centre),
                         density_kg_m3=c.box_density_kg_m3, dofs=DegreesOfFreedom.heave_only())
        return builder.build(self.name)

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def recorder(self, case: Case) -> Recorder:
        c = self.config
        dp = case.parameters.particle_spacing_m
        halfway = 0.25 * (c.tank_length_m - c.box_width_m)
        lines = np.concatenate([centre + dp * np.arange(-2, 3) for centre in (halfway, c.tank_length_m - halfway)])
        top = self._water_depth_m(dp) + c.box_height_m
        gauges = SurfaceGauges("water_level", np.stack([lines, np.zeros_like(lines)], axis=1), np.zeros_like(lines), top)

        def measure(simulation):
            cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m)
            level = float(np.mean(gauges.sample(simulation, cells)["elevation_m"]))
            body = simulation.coupling.states[0]
            return {"water_level_m": level, "box_z_m": float(body.position_m[2]),
                    "box_vz_m_s": float(body.linear_velocity_m_s[2]),
                    "fluid_force_z_n_per_m": float(simulation.coupling.last_forces[0, 2])}

        return Recorder(measure, interval_s=0.002)

    def _water_depth_m(self, dp: float) -> float:
        """The still water as built, whole particle spacings deep, before the box goes in."""
        return round(self.config.water_depth_m / dp) * dp

    def _expected_draft(self) -> float:
        c = self.config
        return c.box_density_kg_m3 / 1000.0 * c.box_height_m

    def _expected_modes(self, dp: float) -> TankModes:
        c = self.config
        depth = self._water_depth_m(dp)
        # the still level once the box floats at its draft: the water that
        # the release leaves is the same volume
        level = depth + c.box_width_m * (self._expected_draft() - c.release_draft_fraction * c.box_height_m) / c.tank_length_m
        tank = Tank(length_m=c.tank_length_m, water_depth_m=level, gravity_m_s2=c.gravity_m_s2)
        box = FloatingBox(length_m=c.box_width_m, height_m=c.box_height_m,
                          relative_density=c.box_density_kg_m3 / 1000.0)
        return tank_modes(tank, grid_spacing_m=0.05 * c.box_height_m, box=box)

    def judge(self, record: RunRecord) -> Verdict:
        case, recorder, summary = record.case, record.recorder, record.summary
        c = self.config
        t = recorder.column("time_s")
        window = t >= t[-1] - c.judge_window_s
        bottom = recorder.column("box_z_m") - 0.5 * c.box_height_m
        draft = float(np.mean(recorder.column("water_level_m")[window] - bottom[window]))
        expected_draft = self._expected_draft()
        modes = self._expected_modes(case.parameters.particle_spacing_m)
        expected_period = modes.heave_period_s()
        z = recorder.column("box_z_m")
        mean = float(np.mean(z[window]))
        crossings = t[1:][(z[:-1] > mean) & (z[1:] <= mean)]
        period = float(np.mean(np.diff(crossings))) if len(crossings) >= 2 else float("nan")
        metrics = {"draft_error": abs(draft - expected_draft) / expected_draft,
                   "draft_m": draft, "heave_period_s": period,
                   "heave_period_ratio": period / expected_period,
                   "final_heave_amplitude_m": float(0.5 * np.ptp(z[window]))}
        reference = {"draft_error": "<= 0.03", "draft_m": expected_draft,
                     "heave_period_s": f"{expected_period:.3f} (linear potential flow, the box in this tank; "
                                       f"the release's share of the motion by mode: {_shares(modes)}; reported only)"}
        return Verdict(metrics, reference, metrics["draft_error"] <= 0.03)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        c = self.config
        t = recorder.column("time_s")
        expected_draft = self._expected_draft()
        bottom = recorder.column("box_z_m") - 0.5 * c.box_height_m
        figure, axis = plt.subplots(figsize=(7, 4))
        axis.plot(t, recorder.column("water_level_m") - bottom, label="fsi draft")
        axis.axhline(expected_draft, color="k", ls="--", label="(rho_b / rho_w) H")
        axis.set(xlabel="t [s]", ylabel="draft [m]", title=f"floating box, dp = H/{c.box_height_m / case.parameters.particle_spacing_m:.0f}")
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)


def _shares(modes: TankModes, least: float = 0.05) -> str:
    shown = [(period, share) for period, share in zip(modes.periods_s, modes.heave_response) if abs(share) >= least]
    return ", ".join(f"{period:.3f} s {share:.0%}" for period, share in shown)
