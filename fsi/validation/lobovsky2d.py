"""Lobovsky et al. (2014) dam break, H = 300 mm: a column 600 mm wide and
300 mm high at the back of a 1610 mm tank; impact pressure on the downstream
wall at sensor 2 (z = 15 mm).

peak_pressure = max p / (rho g H) at the sensor, peak_time = its
t sqrt(g/H); judged against the experiment's band (2.5-97.5 % over the
repeats) and its first impact near t* = 2.6. The water starts at rest with
no gate (the experiment lifts a gate quickly). The pressure is read by
`fsi.run.probes.pressure_at` at one smoothing length in front of the wall.

Scheme defaults (each can be overridden): mDBC walls, because plain DBC
lifts the dry-floor flow off the floor by more than dp and lets it arrive
too early; no artificial viscosity on fluid-wall pairs, because at dp = 5 mm
alpha = 0.1 acts as a viscosity thousands of times water's and, with the
fluid now touching the floor, delays the impact by about 0.4 in t*;
Fourtakas density diffusion against the acoustic noise of the impact;
free-slip mDBC walls (fsi.sph.terms.mdbc), under which the fluid arriving at the
wall meets its resistance on the way in: with walls at rest the gauge rang
at +-5 rho g H in the first contact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.config import dam_break_sound_speed
from fsi.run.probes import pressure_at
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import Recorder, ValidationCase, case_parameters, reference_table

REFERENCE_FILE = "lobovsky2014_H300_sensor2_percentiles.csv"


@dataclass(frozen=True)
class Lobovsky2DConfig:
    column_height_m: float = 0.3
    column_width_m: float = 0.6
    tank_length_m: float = 1.61
    tank_height_m: float = 0.6
    sensor_height_m: float = 0.015
    viscosity_alpha: float = 0.1
    gravity_m_s2: float = 9.81
    end_time_star: float = 3.5          # t sqrt(g/H): past the first impact
    sample_interval_s: float = 1e-4


class Lobovsky2D(ValidationCase):
    name = "lobovsky2d"
    dim = 2
    description = "Lobovsky et al. (2014) dam break, H = 300 mm: wall pressure at sensor 2"

    SCHEME_DEFAULTS = {"wall_treatment": "mdbc", "mdbc_slip": "free_slip", "wall_viscosity_factor": 0.0,
                       "density_diffusion": "fourtakas"}

    def __init__(self, config: Lobovsky2DConfig = Lobovsky2DConfig(), **scheme):
        self.config = config
        self.scheme = {**self.SCHEME_DEFAULTS, **scheme}

    def default_dp(self) -> float:
        # the coarsest of the spacings 10 mm / n from which the peak stays in
        # the band: 2.57, 2.82, 2.69, 2.34 and 2.42 rho g H at dp = 10, 5,
        # 3.33, 2.5 and 2 mm (docs/validation.md)
        return 0.0025

    def build(self, dp: float) -> Case:
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp,
            sound_speed_m_s=dam_break_sound_speed(c.column_height_m, c.gravity_m_s2),
            artificial_viscosity_alpha=c.viscosity_alpha,
            gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
        builder = CaseBuilder(parameters)
        builder.add_fluid_block((0, 0, 0), (c.column_width_m, 0, c.column_height_m))
        builder.add_tank((0, 0, 0), (c.tank_length_m, 0, c.tank_height_m))
        return builder.build(self.name)

    def end_time_s(self) -> float:
        c = self.config
        return c.end_time_star / math.sqrt(c.gravity_m_s2 / c.column_height_m)

    def sensor_point(self, case: Case) -> np.ndarray:
        """On the far wall as built (at a dp that does not divide the tank,
        its filled face, fsi.build.boxes), h into the fluid."""
        wall_x = case.containers[0].inner_upper_m[0]
        return np.array([[wall_x - case.parameters.smoothing_length_m, 0.0, self.config.sensor_height_m]])

    def recorder(self, case: Case) -> Recorder:
        point = self.sensor_point(case)
        return Recorder(lambda simulation: {"sensor2_pa": float(pressure_at(point, simulation)[0])},
                        interval_s=self.config.sample_interval_s)

    def _scaled(self, case, recorder):
        c = self.config
        height = float(case.fluid_blocks[0].extent_m()[2])       # H as filled: the run's own column
        t_star = recorder.column("time_s") * math.sqrt(c.gravity_m_s2 / height)
        p_star = recorder.column("sensor2_pa") / (case.parameters.reference_density_kg_m3 * c.gravity_m_s2 * height)
        return t_star, p_star

    def judge(self, record: RunRecord) -> Verdict:
        case, recorder, summary = record.case, record.recorder, record.summary
        t_star, p_star = self._scaled(case, recorder)
        peak = int(np.argmax(p_star))
        _, band = reference_table(REFERENCE_FILE)
        first_impact = band[:, 0] < 3.5
        metrics = {"peak_pressure": float(p_star[peak]), "peak_time": float(t_star[peak])}
        if t_star[-1] < 2.8:
            # the run ended before the experiment's impact window: no peak to judge
            metrics = {key: float("nan") for key in metrics}
        reference = {"peak_pressure": "[1.2, 2.6] p/(rho g H) (Lobovsky et al. 2014 band)",
                     "peak_time": "2.6 +- 0.2 t sqrt(g/H)",
                     "experiment_median_peak": float(band[first_impact, 2].max()),
                     "experiment_p97.5_peak": float(band[first_impact, 3].max()),
                     "experiment_median_peak_time": float(band[first_impact, 0][np.argmax(band[first_impact, 2])])}
        passed = bool(1.2 <= metrics["peak_pressure"] <= 2.6 and abs(metrics["peak_time"] - 2.6) <= 0.2)
        return Verdict(metrics, reference, passed)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        t_star, p_star = self._scaled(case, recorder)
        _, band = reference_table(REFERENCE_FILE)
        figure, axis = plt.subplots(figsize=(7, 4))
        axis.fill_between(band[:, 0], band[:, 1], band[:, 3], color="0.8", label="experiment 2.5-97.5 %")
        axis.plot(band[:, 0], band[:, 2], "k", lw=1, label="experiment median")
        axis.plot(t_star, p_star, "C0", lw=1, label=f"fsi, dp = {case.parameters.particle_spacing_m * 1000:g} mm")
        axis.set(xlabel="t sqrt(g/H)", ylabel="p / (rho g H)", xlim=(1.5, t_star[-1]),
                 title="Lobovsky et al. (2014), H = 300 mm, sensor 2")
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
