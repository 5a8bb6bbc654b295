"""A large wave overtops a seawall and floods the promenade (seed Fig. 4).

2D flume at lab scale: a piston paddle at the left makes a solitary wave
(Goring 1978) in still water of depth d; at the right end a vertical seawall
whose crest stands a freeboard above the still water carries a promenade
that ends at a building front (the tank's end wall). Gauges along the
promenade give the water depth on it; the headline is the maximum water
height over the promenade, and the overtopping volume per metre of wall.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fsi.build.boxes import whole_spacings
from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.run.measurements import PressureProbes, StructureLoad, SurfaceGauges
from fsi.run.scene import RunRecord, Scene, ScenarioEntry
from fsi.bodies.waves import GoringSolitaryWave


@dataclass(frozen=True)
class HarbourConfig:
    particle_spacing_m: float = 0.01       # dp [m]
    end_time_s: float = 4.0                # [s]
    water_depth_m: float = 0.2             # still water in front of the seawall [m]
    wave_height_m: float = 0.1             # solitary wave height [m]
    flume_length_m: float = 3.0            # paddle rest position to seawall face [m]
    freeboard_m: float = 0.05              # seawall crest above still water [m]
    promenade_length_m: float = 1.0        # seawall face to the building front [m]
    output_interval_s: float = 0.05
    sample_interval_s: float = 0.01
    artificial_viscosity_alpha: float = 0.05


def build(config: HarbourConfig = HarbourConfig()) -> Scene:
    dp = config.particle_spacing_m
    d, wave = config.water_depth_m, config.wave_height_m
    # c0 = 10 x the crest particle speed bound sqrt(g (d + H)), twice over for the overtopping jet
    sound_speed = 20.0 * math.sqrt(9.81 * (d + wave))
    parameters = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=sound_speed,
                               artificial_viscosity_alpha=config.artificial_viscosity_alpha)
    builder = CaseBuilder(parameters)
    layers = parameters.wall_layers
    paddle_back = -layers * dp
    wall_x = config.flume_length_m
    crest = whole_spacings(d + config.freeboard_m, dp)
    end_x = wall_x + config.promenade_length_m
    builder.add_tank((paddle_back - dp, 0, 0), (end_x, 0, crest + 3 * (d + wave)))
    builder.add_fluid_block((0, 0, 0), (wall_x, 0, d))
    paddle = GoringSolitaryWave(wave, d, reference_point_m=(0.0, 0.0, 0.0))
    builder.add_boundary_block((paddle_back, 0, 0), (0, 0, whole_spacings(2 * (d + wave), dp)), motion=paddle,
                               name="paddle", wet_faces=("+x",))
    builder.add_boundary_block((wall_x, 0, 0), (end_x, 0, crest), name="seawall")
    case = builder.build("harbour")
    top = crest + 3 * (d + wave)
    promenade = SurfaceGauges.along("promenade", wall_x + 2 * dp, end_x - 2 * dp, 5 * dp, crest, top)
    offshore = SurfaceGauges.wave_gauge("offshore_gauge", 0.5 * wall_x, 0.0, top)
    load = StructureLoad("seawall_load", "seawall", moment_point_m=(wall_x, 0.0, 0.0))
    face = PressureProbes("seawall_face", [[wall_x - 0.5 * dp, 0.0, z] for z in (0.25 * d, 0.5 * d, 0.9 * d)])

    def summarise(record: RunRecord) -> dict:
        depth = record.series["promenade"]["depth_m"]
        elevation = record.series["offshore_gauge"]["elevation_m"][:, 0] - d
        return {"max_water_height_on_promenade_m": float(depth.max()),
                "offshore_wave_height_m": float(np.nanmax(elevation)),
                "paddle_stroke_m": paddle.stroke_m,
                "overtopped_fluid_volume_m2": _overtopped_volume(record, wall_x, crest)}

    return Scene("harbour", case, config, config.end_time_s, config.output_interval_s, config.sample_interval_s,
                 [promenade, offshore, load, face], summarise)


def _overtopped_volume(record: RunRecord, wall_x: float, crest: float) -> float:
    """Fluid volume per metre [m^2] on or above the promenade at the end, or
    that left the domain (all that left went over the wall)."""
    state = record.case.state
    on_promenade = state.fluid & (state.position[:, 0] > wall_x) & (state.position[:, 2] > crest)
    volume = float(np.sum(state.mass[on_promenade] / state.density[on_promenade], dtype=np.float64))
    dp = record.case.parameters.particle_spacing_m
    return volume + record.summary.removed_fluid * dp * dp


SCENARIO = ScenarioEntry("harbour", "a solitary wave overtops a seawall and floods the promenade (2D, seed Fig. 4)",
                         HarbourConfig, build)

if __name__ == "__main__":              # python scenarios/NAME.py [fsi run options]
    import sys

    from fsi.cli import main
    raise SystemExit(main(["run", __file__, *sys.argv[1:]]))
