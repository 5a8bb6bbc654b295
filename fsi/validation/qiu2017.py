"""Qiu et al. (2017) 2D blocks in a tank of water: a light block rising from
the floor (`buoyant_block_rising`) and a heavy block sinking from the free
surface (`block_sinking`).

y_error = RMS(y_sim - y_exp) / block height, y the block centroid height above
the tank floor, at the experiment's sample times.

Set-up assumptions (the data files' set-up is second-hand, from a public
script, and is completed here):
- Rising block (49 x 24 mm, 800.52 kg/m^3): the still-water level with the
  block afloat is 55.3 mm, the level that its final centroid height (48.1 mm
  = level - draft + h/2, draft 0.8 h) implies; with the block submerged on
  the floor the water stands w h (1 - 0.8) / W = 1.57 mm higher. The block
  starts `start_gap_dp` dp above the floor with water under it, centred in
  the 150 mm tank (a block flat on a DBC floor would first have to be
  reached by water from the sides).
- Sinking block (20 x 20 mm, 2120 kg/m^3): centre at the free surface of
  131 mm of water, centred in the tank; the run ends when the experiment's
  block has reached the floor (0.40 s).
Both are free in the plane (x, z and rotation about y).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..case import Case, CaseBuilder
from ..config import SPHParameters, dam_break_sound_speed
from ..geometry import box_prism
from .common import Recorder, ValidationCase, reference_table


@dataclass(frozen=True)
class BlockConfig:
    block_width_m: float
    block_height_m: float
    block_density_kg_m3: float
    water_level_m: float            # still-water level with the block where it starts
    start_centre_height_m: float    # block centroid above the floor at t = 0 (before any gap)
    tank_width_m: float = 0.15
    # physical (laminar, Lo & Shao) viscosity instead of Monaghan's, whose
    # effective viscosity alpha h c0 / 8 is 40 x water's even at alpha = 0.01
    # and dp = 2 mm (y_error sinking / rising: 0.34 / 0.38 with alpha 0.01,
    # 0.27 / 0.35 laminar with Fourtakas diffusion)
    viscosity_alpha: float = 0.0
    laminar_viscosity_m2_s: float = 1.0e-6
    start_gap_dp: float = 2.0       # water under a block that starts on the floor, in dp
    gravity_m_s2: float = 9.81
    end_time_s: float = 1.45


RISING = BlockConfig(block_width_m=0.049, block_height_m=0.024, block_density_kg_m3=800.52,
                     water_level_m=0.0553 + 0.049 * 0.024 * (1 - 0.80052) / 0.15,
                     start_centre_height_m=0.012, end_time_s=1.5)
SINKING = BlockConfig(block_width_m=0.02, block_height_m=0.02, block_density_kg_m3=2120.0,
                      water_level_m=0.131, start_centre_height_m=0.131, end_time_s=0.41)


class Qiu2017Block(ValidationCase):
    dim = 2

    def __init__(self, name: str, config: BlockConfig, data_file: str, description: str, **scheme):
        self.name = name
        self.config = config
        self.data_file = data_file
        self.description = description
        self.scheme = scheme

    def default_dp(self) -> float:
        return 0.002

    def build(self, dp: float) -> Case:
        c = self.config
        scheme = {"density_diffusion": "fourtakas", "laminar_viscosity_m2_s": c.laminar_viscosity_m2_s,
                  **self.scheme}
        parameters = SPHParameters(dim=2, particle_spacing_m=dp,
                                   sound_speed_m_s=dam_break_sound_speed(c.water_level_m, c.gravity_m_s2),
                                   artificial_viscosity_alpha=c.viscosity_alpha,
                                   gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2), **scheme)
        builder = CaseBuilder(parameters)
        level = round(c.water_level_m / dp) * dp
        width = round(c.tank_width_m / dp) * dp
        builder.add_fluid_block((0, 0, 0), (width, 0, level))
        builder.add_tank((0, 0, 0), (width, 0, level + 0.05))
        resting_on_floor = c.start_centre_height_m <= 0.5 * c.block_height_m + 1e-12
        centre_z = c.start_centre_height_m + (c.start_gap_dp * dp if resting_on_floor else 0.0)
        builder.add_body("block", box_prism(c.block_width_m, c.block_height_m, (0.5 * width, 0.0, centre_z)),
                         density_kg_m3=c.block_density_kg_m3)
        return builder.build(self.name)

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def recorder(self, case: Case) -> Recorder:
        def measure(simulation):
            body = simulation.coupling.body_states()[0]
            return {"block_x_m": float(body.position_m[0]), "block_y_m": float(body.position_m[2]),
                    "block_angle_rad": float(2 * math.atan2(body.orientation_wxyz[2], body.orientation_wxyz[0]))}
        return Recorder(measure, interval_s=0.002)

    def judge(self, case, recorder, summary):
        _, data = reference_table(self.data_file)
        t = recorder.column("time_s")
        # a digitised first point a hair before t = 0 is the start
        sample_t = np.clip(data[:, 0], 0.0, None)
        covered = sample_t <= t[-1] + 1e-9
        simulated = np.interp(sample_t[covered], t, recorder.column("block_y_m"))
        y_error = float(np.sqrt(np.mean((simulated - data[covered, 1]) ** 2)) / self.config.block_height_m)
        if not covered.all():         # the run stopped before the data's end
            y_error = float("nan")
        metrics = {"y_error": y_error,
                   "max_abs_angle_deg": float(np.degrees(np.abs(recorder.column("block_angle_rad")).max()))}
        return metrics, {"y_error": "<= 0.10 (Qiu et al. 2017 experiment)"}, y_error <= 0.10

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        _, data = reference_table(self.data_file)
        figure, axis = plt.subplots(figsize=(7, 4))
        axis.plot(recorder.column("time_s"), recorder.column("block_y_m") * 1000,
                  label=f"fsi, dp = {case.parameters.particle_spacing_m * 1000:g} mm")
        axis.plot(data[:, 0], data[:, 1] * 1000, "ko", ms=3, label="Qiu et al. (2017), experiment")
        axis.set(xlabel="t [s]", ylabel="centroid height [mm]", title=self.description)
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)


def BuoyantBlockRising(**scheme) -> Qiu2017Block:
    return Qiu2017Block("buoyant_block_rising", RISING, "qiu2017_buoyant_block_rising_2d_y.csv",
                        "Qiu et al. (2017) light block rising from the tank floor (2D)", **scheme)


def BlockSinking(**scheme) -> Qiu2017Block:
    return Qiu2017Block("block_sinking", SINKING, "qiu2017_sinking_block_2d_y.csv",
                        "Qiu et al. (2017) heavy block sinking from the free surface (2D)", **scheme)
