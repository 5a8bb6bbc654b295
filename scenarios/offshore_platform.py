"""A solitary wave on an offshore platform: legs and a deck (seed Fig. 1).

3D, lab scale: the water flows between and around the legs, which a 2D
section cannot represent. A Goring piston paddle makes a solitary wave in a
narrow flume; the platform stands on two round legs on the flume's centre
line, its deck's underside below the wave crest, so the wave strikes both
the legs and the deck (wave-in-deck loading). The default resolution is
coarse (the legs are three particles across); --dp refines it.

Headline numbers: the maximum horizontal and vertical force on the platform
(legs and deck together, and the deck alone), and the incident wave height
measured upstream.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from fsi.build.boxes import whole_spacings
from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.run.measurements import StructureLoad, SurfaceGauges
from fsi.run.scene import RunRecord, Scene, ScenarioEntry
from fsi.bodies.waves import GoringSolitaryWave


@dataclass(frozen=True)
class OffshorePlatformConfig:
    particle_spacing_m: float = 0.0125     # dp [m]
    end_time_s: float = 1.9                # [s] the crest passes the platform at about 1.4 s
    water_depth_m: float = 0.1             # [m]
    wave_height_m: float = 0.04            # solitary wave [m]
    flume_width_m: float = 0.15            # [m]
    flume_length_m: float = 1.4            # paddle rest position to the far wall [m]
    platform_x_m: float = 0.95             # upstream leg axis [m]
    leg_spacing_m: float = 0.2             # between the two leg axes, along the flume [m]
    leg_diameter_m: float = 0.0375         # [m]
    deck_width_m: float = 0.1              # across the flume [m]
    deck_thickness_m: float = 0.025        # [m]
    deck_clearance_m: float = 0.02         # deck underside above still water [m]
    output_interval_s: float = 0.05
    sample_interval_s: float = 0.005
    artificial_viscosity_alpha: float = 0.1
    wall_treatment: str = "dbc"            # "dbc" or "mdbc" (fsi.sph.terms.mdbc)
    mdbc_slip: str = "zero"                # fixed mDBC walls' velocity: zero, free_slip, no_slip


def build(config: OffshorePlatformConfig = OffshorePlatformConfig()) -> Scene:
    dp = config.particle_spacing_m
    d, wave = config.water_depth_m, config.wave_height_m
    # 10 x the largest particle speed, bounded by the long-wave celerity sqrt(g (d + H))
    parameters = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=10 * math.sqrt(9.81 * (d + wave)),
                               artificial_viscosity_alpha=config.artificial_viscosity_alpha,
                               wall_treatment=config.wall_treatment, mdbc_slip=config.mdbc_slip)
    builder = CaseBuilder(parameters)
    layers = parameters.wall_layers
    half = 0.5 * whole_spacings(config.flume_width_m, 2 * dp)
    length = whole_spacings(config.flume_length_m, dp)
    top = whole_spacings(d + config.deck_clearance_m + config.deck_thickness_m + 2 * wave, dp)
    paddle = GoringSolitaryWave(wave, d)
    builder.add_tank((-(layers + 1) * dp, -half, 0), (length, half, top))
    builder.add_fluid_block((0, -half, 0), (length, half, whole_spacings(d, dp)))
    builder.add_boundary_block((-layers * dp, -half, 0), (0, half, top), motion=paddle, name="paddle",
                               wet_faces=("+x",))
    deck_bottom = d + config.deck_clearance_m
    deck_top = deck_bottom + config.deck_thickness_m
    for x in (config.platform_x_m, config.platform_x_m + config.leg_spacing_m):
        leg = trimesh.creation.cylinder(radius=0.5 * config.leg_diameter_m, height=deck_bottom, sections=64)
        leg.apply_translation([x, 0.0, 0.5 * deck_bottom])
        builder.add_structure(leg, name="legs")
    overhang = config.leg_diameter_m
    deck = trimesh.creation.box(extents=(config.leg_spacing_m + 2 * overhang, config.deck_width_m,
                                         config.deck_thickness_m))
    deck.apply_translation([config.platform_x_m + 0.5 * config.leg_spacing_m, 0.0, 0.5 * (deck_bottom + deck_top)])
    builder.add_structure(deck, name="deck")
    case = builder.build("offshore_platform")
    platform = StructureLoad("platform_load", ("legs", "deck"), moment_point_m=(config.platform_x_m, 0.0, 0.0))
    deck_load = StructureLoad("deck_load", "deck")
    incident = SurfaceGauges.wave_gauge("incident_gauge", 0.5 * config.platform_x_m, 0.0, top)

    def summarise(record: RunRecord) -> dict:
        force = record.series["platform_load"]["force_n"]
        deck_force = record.series["deck_load"]["force_n"]
        eta = record.series["incident_gauge"]["elevation_m"][:, 0] - d
        return {"platform_max_vertical_force_n": float(np.nanmax(np.abs(force[:, 2] - np.nanmedian(force[:, 2])))),
                "deck_max_uplift_n": float(np.nanmax(deck_force[:, 2])),
                "incident_wave_height_m": float(np.nanmax(eta)),
                "paddle_stroke_m": paddle.stroke_m}

    return Scene("offshore_platform", case, config, config.end_time_s, config.output_interval_s,
                 config.sample_interval_s, [platform, deck_load, incident], summarise)


SCENARIO = ScenarioEntry("offshore_platform", "a solitary wave on a platform with legs and a deck "
                         "(3D, seed Fig. 1)", OffshorePlatformConfig, build, dims=(3,))

if __name__ == "__main__":              # python scenarios/NAME.py [fsi run options]
    import sys

    from fsi.cli import main
    raise SystemExit(main(["run", __file__, *sys.argv[1:]]))
