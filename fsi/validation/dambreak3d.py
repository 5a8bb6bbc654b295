"""A short 3D dam break: the Martin & Moyce (1952) n^2 = 2 column extruded
across a channel (column a x W x 2a, tank 6a x W), run to the end of their
Table 2. The front along the channel is compared with their surge front
(the flow is 2D-like in a straight channel), which makes the case a
regression check of the 3D path as well as a throughput case.

front_error as in dambreak2d: mean |Z_sim - Z_exp| / Z_exp, Z = x_front / a.
Passed when front_error <= 0.15 (coarse 3D), no fluid was ever found inside
the channel's walls (`leaked`, fsi.sph.guards) and none left the domain
(`removed_fluid`).

The scene is an extrusion across the channel, so it also runs as its 2D
section when asked (`fsi validate dambreak3d --dim 2`): the same builder
with dim = 2 keeps the x-z extents and drops the channel width."""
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
class DamBreak3DConfig:
    column_width_m: float = 0.1          # a
    channel_width_m: float = 0.2         # W
    tank_length_columns: float = 6.0
    tank_height_columns: float = 2.5
    viscosity_alpha: float = 0.1
    gravity_m_s2: float = 9.81
    front_time_scaled_end: float = 3.4   # T = t sqrt(2g/a)


def dam_break_3d_case(config: DamBreak3DConfig, dp: float, dim: int = 3, **scheme) -> Case:
    c = config
    a = c.column_width_m
    parameters = case_parameters(
        scheme, dim=dim, particle_spacing_m=dp,
        sound_speed_m_s=dam_break_sound_speed(2 * a, c.gravity_m_s2),
        artificial_viscosity_alpha=c.viscosity_alpha,
        gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0, 0, 0), (a, c.channel_width_m, 2 * a))
    builder.add_tank((0, 0, 0), (c.tank_length_columns * a, c.channel_width_m, c.tank_height_columns * a))
    return builder.build("dambreak3d")


class DamBreak3D(ValidationCase):
    name = "dambreak3d"
    dim = 3
    dims = (3, 2)
    description = "3D dam break (Martin & Moyce column across a channel): front and throughput"

    def __init__(self, config: DamBreak3DConfig = DamBreak3DConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        return self.config.column_width_m / 10

    def in_dimension(self, dim: int) -> "DamBreak3D":
        section = DamBreak3D(self.config, **self.scheme)
        section.dim = dim
        return section

    def build(self, dp: float) -> Case:
        return dam_break_3d_case(self.config, dp, self.dim, **self.scheme)

    def end_time_s(self) -> float:
        c = self.config
        return c.front_time_scaled_end / math.sqrt(2 * c.gravity_m_s2 / c.column_width_m)

    def recorder(self, case: Case) -> Recorder:
        def measure(simulation):
            state = simulation.state
            x = state.position[state.fluid, 0]
            return {"front_m": float(x.max())}
        return Recorder(measure, interval_s=0.002)

    def _front(self, case, recorder):
        """Z = x / a against T = t sqrt(2g/a), a the column's width as filled
        (at a dp that does not divide it, the particles that fit, fsi.build.boxes)."""
        a = float(case.fluid_blocks[0].extent_m()[0])
        _, front = reference_table("martin_moyce_1952_ocellaris_front_n2_2.csv")
        t = recorder.column("time_s") * math.sqrt(2 * self.config.gravity_m_s2 / a)
        return t, recorder.column("front_m") / a, front

    def judge(self, record: RunRecord) -> Verdict:
        case, recorder, summary = record.case, record.recorder, record.summary
        t, z, front = self._front(case, recorder)
        usable = front[:, 0] <= t[-1]
        error = mean_relative_error(np.interp(front[usable, 0], t, z), front[usable, 1]) if usable.all() else float("nan")
        # leaked: fluid ever found inside the channel's walls; removed: fluid that left the domain
        metrics = {"front_error": error, "leaked": summary.leaked_fluid, "removed_fluid": summary.removed_fluid}
        reference = {"front_error": "<= 0.15 (Martin & Moyce 1952 Table 2, coarse 3D)", "leaked": "0",
                     "removed_fluid": "0"}
        passed = error <= 0.15 and summary.leaked_fluid == 0 and summary.removed_fluid == 0
        return Verdict(metrics, reference, passed)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        t, z, front = self._front(case, recorder)
        figure, axis = plt.subplots(figsize=(6, 4))
        axis.plot(t, z, label="fsi 3D")
        axis.plot(front[:, 0], front[:, 1], "ko", label="Martin & Moyce (1952)")
        axis.set(xlabel="T = t sqrt(2g/a)", ylabel="Z = x / a", title="3D dam break front")
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
