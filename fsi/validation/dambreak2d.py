"""Martin & Moyce (1952) dam break, n^2 = 2: a water column of width a and
height 2a (a = 0.05715 m) against the back wall of a long open tank.

front_error  = mean |Z_sim - Z_exp| / Z_exp, Z = x_front / a at their
               Table 2 times T = t sqrt(2g/a); x from the back wall.
height_error = the same for the residual column height at the back wall,
               eta = H / (2a), their Table 6 at tau = t sqrt(g/a).
The front is the largest x of a fluid particle centre; the residual height the
largest z of a fluid particle centre within 2 dp of the back wall.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.config import dam_break_sound_speed
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import Recorder, ValidationCase, case_parameters, mean_relative_error, reference_table


@dataclass(frozen=True)
class DamBreak2DConfig:
    column_width_m: float = 0.05715        # a
    column_height_ratio: float = 2.0       # n^2
    tank_length_columns: float = 20.0      # tank length / a: the front never reaches the end wall
    tank_height_columns: float = 4.0
    # Monaghan alpha: the residual column is sensitive to the wall friction that
    # alpha exerts through DBC (height_error 0.06 / 0.09 / 0.12 at 0.02 / 0.05 / 0.1,
    # dp = a/30), the front the other way round (0.107 / 0.089 / 0.073)
    viscosity_alpha: float = 0.05
    gravity_m_s2: float = 9.81
    end_time_s: float = 0.57               # last Table 6 point, tau = 7.4


class DamBreak2D(ValidationCase):
    name = "dambreak2d"
    dim = 2
    description = "Martin & Moyce (1952) 2D dam break, n^2 = 2: surge front and residual column"

    def __init__(self, config: DamBreak2DConfig = DamBreak2DConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        # the coarsest of a/20, a/30, a/40 that meets both targets (errors
        # 0.071/0.086, 0.089/0.095, 0.100/0.090): the front converges ahead
        # of the experiment, so finer is not closer
        return self.config.column_width_m / 20

    def build(self, dp: float) -> Case:
        c = self.config
        a = c.column_width_m
        height = c.column_height_ratio * a
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp,
            sound_speed_m_s=dam_break_sound_speed(height, c.gravity_m_s2),
            artificial_viscosity_alpha=c.viscosity_alpha,
            gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
        builder = CaseBuilder(parameters)
        builder.add_fluid_block((0, 0, 0), (a, 0, height))
        builder.add_tank((0, 0, 0), (c.tank_length_columns * a, 0, c.tank_height_columns * a))
        return builder.build(self.name)

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def recorder(self, case: Case) -> Recorder:
        dp = case.parameters.particle_spacing_m

        def measure(simulation):
            state = simulation.state
            fluid = state.fluid
            x = state.position[fluid, 0]
            z = state.position[fluid, 2]
            at_wall = x < 2 * dp
            return {"front_m": float(x.max()), "column_height_m": float(z[at_wall].max()) if at_wall.any() else 0.0}

        return Recorder(measure, interval_s=0.002)

    @staticmethod
    def _column(case: Case) -> tuple[float, float]:
        """(width a, height) [m] of the column as filled: at a dp that does
        not divide a, the particles that fit (fsi.build.case), and the curves are
        scaled by what the run holds."""
        width, _, height = case.fluid_blocks[0].extent_m()
        return float(width), float(height)

    def _curves(self, case, recorder):
        a, column_height = self._column(case)
        g = self.config.gravity_m_s2
        t = recorder.column("time_s")
        _, front = reference_table("martin_moyce_1952_ocellaris_front_n2_2.csv")
        _, height = reference_table("martin_moyce_1952_ocellaris_height_n2_2.csv")
        front_t = front[:, 0] / math.sqrt(2 * g / a)
        height_t = height[:, 0] / math.sqrt(g / a)
        sim_front = recorder.column("front_m") / a
        sim_height = recorder.column("column_height_m") / column_height
        return t, front, height, front_t, height_t, sim_front, sim_height

    def judge(self, record: RunRecord) -> Verdict:
        case, recorder, summary = record.case, record.recorder, record.summary
        t, front, height, front_t, height_t, sim_front, sim_height = self._curves(case, recorder)
        front_ok = front_t <= t[-1]
        height_ok = height_t <= t[-1]
        front_error = mean_relative_error(np.interp(front_t[front_ok], t, sim_front), front[front_ok, 1]) \
            if front_ok.all() else float("nan")
        height_error = mean_relative_error(np.interp(height_t[height_ok], t, sim_height), height[height_ok, 1]) \
            if height_ok.all() else float("nan")
        metrics = {"front_error": front_error, "height_error": height_error}
        reference = {"front_error": "<= 0.10 (Martin & Moyce 1952, Table 2)",
                     "height_error": "<= 0.10 (Martin & Moyce 1952, Table 6)"}
        passed = front_error <= 0.10 and height_error <= 0.10
        return Verdict(metrics, reference, passed)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        t, front, height, _, _, sim_front, sim_height = self._curves(case, recorder)
        a, _ = self._column(case)
        g = self.config.gravity_m_s2
        figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
        left.plot(t * math.sqrt(2 * g / a), sim_front, label=f"fsi, dp = a/{a / case.parameters.particle_spacing_m:.0f}")
        left.plot(front[:, 0], front[:, 1], "ko", label="Martin & Moyce (1952)")
        left.set(xlabel="T = t sqrt(2g/a)", ylabel="Z = x / a", title="surge front", xlim=(0, 3.6), ylim=(1, 4.5))
        right.plot(t * math.sqrt(g / a), sim_height, label="fsi")
        right.plot(height[:, 0], height[:, 1], "ko", label="Martin & Moyce (1952)")
        right.set(xlabel="tau = t sqrt(g/a)", ylabel="eta = H / (2a)", title="residual column")
        for axis in (left, right):
            axis.legend()
            axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
