"""Regular waves on a breakwater whose seaward layer is made of blocks
(seed Figs. 2-3).

2D flume at lab scale: a piston paddle (first-order Biesel transfer
function) makes regular waves that run up a rubble-mound breakwater; by
default it absorbs the waves the breakwater reflects back to it
(fsi.bodies.absorption.AbsorbingPiston), so that a long run does not fill
with re-reflected waves. The
breakwater is an impermeable core of slope 1:cot_alpha under an armour layer
of square blocks (one mesh of many blocks) standing off the core with gaps
between them, so the water flows through the armour. Gauges above the slope
give the run-up (the highest wet elevation above still water); tracer
particles starting in the gaps of the armour layer below still water are
followed as the waves drive them through it. Two gauges a quarter
wavelength apart seaward of the toe separate the incident and reflected
waves over the run's last two periods (fsi.run.wave_separation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fsi.build.boxes import whole_spacings
from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.build.geometry import polygon_prism, polygons_prism
from fsi.run.measurements import SurfaceGauges, Tracers
from fsi.run.scene import RunRecord, Scene, ScenarioEntry
from fsi.run.wave_separation import incident_and_reflected
from fsi.bodies.absorption import AbsorbingPiston
from fsi.bodies.waves import PistonRegularWaves


@dataclass(frozen=True)
class BreakwaterConfig:
    particle_spacing_m: float = 0.01       # dp [m]
    end_time_s: float = 5.0                # [s] three periods after the ramp and the travel to the toe
    water_depth_m: float = 0.25            # still water [m]
    wave_height_m: float = 0.06            # target regular wave height [m]
    wave_period_s: float = 1.0             # [s]
    toe_x_m: float = 2.5                   # paddle rest position to the breakwater toe [m]
    slope_cot: float = 1.5                 # seaward slope 1 : slope_cot
    crest_height_m: float = 0.4            # breakwater crest [m]
    crest_width_m: float = 0.3             # [m]
    block_size_m: float = 0.06             # armour block edge [m]
    block_gap_m: float = 0.03              # gap between blocks, and between blocks and core [m]
    tracer_count: int = 40
    seed: int = 1                          # tracer choice
    output_interval_s: float = 0.05
    sample_interval_s: float = 0.01
    artificial_viscosity_alpha: float = 0.05
    absorbing_paddle: bool = True          # the paddle absorbs what comes back (False: a plain piston)


def armour_blocks(config: BreakwaterConfig):
    """Square blocks along the seaward slope, their faces parallel to it, a
    gap off the core's surface and a gap apart: one mesh."""
    angle = math.atan(1.0 / config.slope_cot)
    along = np.array([math.cos(angle), math.sin(angle)])       # up the slope (x, z)
    normal = np.array([-math.sin(angle), math.cos(angle)])     # out of the slope
    size, gap = config.block_size_m, config.block_gap_m
    slope_length = config.crest_height_m / math.sin(angle)
    corners = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * size
    blocks = []
    s = gap + 0.5 * size
    while s + 0.5 * size <= slope_length:
        centre = np.array([config.toe_x_m, 0.0]) + s * along + (gap + 0.5 * size) * normal
        blocks.append(centre + corners[:, :1] * along + corners[:, 1:] * normal)
        s += size + gap
    return polygons_prism(blocks)


def build(config: BreakwaterConfig = BreakwaterConfig()) -> Scene:
    dp = config.particle_spacing_m
    d, wave = config.water_depth_m, config.wave_height_m
    sound_speed = 20.0 * math.sqrt(9.81 * (d + wave))
    parameters = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=sound_speed,
                               artificial_viscosity_alpha=config.artificial_viscosity_alpha)
    builder = CaseBuilder(parameters)
    paddle_motion = PistonRegularWaves(wave, config.wave_period_s, d)
    layers = parameters.wall_layers
    back = -layers * dp - whole_spacings(0.5 * paddle_motion.stroke_m + dp, dp)     # room for the backstroke
    toe = config.toe_x_m
    crest_start = toe + config.crest_height_m * config.slope_cot
    end_x = whole_spacings(crest_start + config.crest_width_m + 0.3, dp)
    top = whole_spacings(config.crest_height_m + 0.3, dp)
    builder.add_tank((back - dp, 0, 0), (end_x, 0, top))
    builder.add_fluid_block((0, 0, 0), (end_x, 0, d))
    # the absorber reads two spacings in front of the face (as in wave_absorption2d)
    motion = AbsorbingPiston(paddle_motion, gauge_offset_m=2 * dp) if config.absorbing_paddle else paddle_motion
    builder.add_boundary_block((-layers * dp, 0, 0), (0, 0, top), motion=motion, name="paddle", wet_faces=("+x",))
    core = polygon_prism([(toe, 0.0), (end_x, 0.0), (end_x, config.crest_height_m),
                          (crest_start, config.crest_height_m)])
    builder.add_structure(core, name="core")
    builder.add_structure(armour_blocks(config), name="armour")
    case = builder.build("breakwater")

    def slope_ground(x):
        return np.clip((x - toe) / config.slope_cot, 0.0, config.crest_height_m)

    runup = SurfaceGauges.along("slope", toe, crest_start + config.crest_width_m, 2 * dp, slope_ground, top)
    incident = SurfaceGauges.wave_gauge("incident_gauge", 0.5 * toe, 0.0, top)
    quarter = 0.5 * math.pi / paddle_motion.wave_number_m
    pair = SurfaceGauges("separation_gauges", np.array([[0.5 * toe, 0.0], [0.5 * toe + quarter, 0.0]]), 0.0, top)
    # tracers start in the armour layer below still water, in the gaps between the blocks
    armour_top = d * config.slope_cot
    tracers = Tracers.in_box("tracers", case, (toe, -1.0, 0.0), (toe + armour_top, 1.0, d), config.tracer_count,
                             seed=config.seed)

    def summarise(record: RunRecord) -> dict:
        elevation = record.series["slope"]["elevation_m"]
        incident_eta = record.series["incident_gauge"]["elevation_m"][:, 0] - d
        settled = record.series["incident_gauge"]["time_s"] > 2 * config.wave_period_s
        path = record.series["tracers"]["position_m"]
        # a tracer that went at least one block length up or down the slope passed a gap
        excursion = np.nanmax(path[:, :, 0], axis=0) - np.nanmin(path[:, :, 0], axis=0)
        through = excursion > config.block_size_m + config.block_gap_m
        incident_amplitude, reflected_amplitude = _separated(record.series["separation_gauges"])
        return {"run_up_m": float(np.nanmax(elevation) - d) if np.isfinite(elevation).any() else float("nan"),
                "paddle_stroke_m": paddle_motion.stroke_m,
                "incident_wave_height_m": float(np.nanmax(incident_eta[settled]) - np.nanmin(incident_eta[settled]))
                if settled.any() else float("nan"),
                "tracers_through_a_gap": int(np.count_nonzero(through)),
                "separated_incident_height_m": 2 * incident_amplitude,
                "reflection_coefficient": reflected_amplitude / incident_amplitude
                if incident_amplitude > 0 else float("nan")}

    def _separated(series) -> tuple[float, float]:
        """(|a_I|, |a_R|) [m] over the last two periods (nan before the ramp is over)."""
        t = series["time_s"]
        last = t >= max(t[-1] - 2 * config.wave_period_s, 2 * config.wave_period_s) if len(t) else t > 0
        eta = series["elevation_m"][last] - d
        if last.sum() < 8 or not np.isfinite(eta).all():
            return float("nan"), float("nan")
        a_i, a_r = incident_and_reflected(t[last], eta[:, 0], eta[:, 1], 2 * math.pi / config.wave_period_s,
                                          paddle_motion.wave_number_m, 0.0, quarter)
        return abs(a_i), abs(a_r)

    return Scene("breakwater", case, config, config.end_time_s, config.output_interval_s,
                 config.sample_interval_s, [runup, incident, pair, tracers], summarise, seed=config.seed)


SCENARIO = ScenarioEntry("breakwater", "regular waves run up a breakwater with an armour layer of blocks "
                         "(2D, seed Figs. 2-3)", BreakwaterConfig, build)

if __name__ == "__main__":              # python scenarios/NAME.py [fsi run options]
    import sys

    from fsi.cli import main
    raise SystemExit(main(["run", __file__, *sys.argv[1:]]))
