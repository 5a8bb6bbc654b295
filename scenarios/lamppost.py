"""A bore runs along a promenade, through a balustrade and against a lamppost
(seed Fig. 5).

3D, lab scale: a lamppost is a column the water flows around, which a 2D
section cannot represent (it would be a wall across the whole promenade).
A dam break at the left end of a narrow strip of promenade makes the bore;
it passes a balustrade (posts and a top rail across the strip) and then
hits a round lamppost on the strip's centre line. The default resolution is
coarse (the post is three particles across) so that the run fits in a few
minutes on two cores; --dp refines it. The walls are mDBC with free slip,
which removes DBC's gap of about 2 dp between the thin sheet and the floor
and around the post (wall_treatment = "dbc" for DBC).

Headline numbers: the maximum horizontal force on the lamppost and on the
balustrade, the time of the lamppost's peak, the maximum water depth in
front of the lamppost, and how far above the floor the sheet past the
balustrade runs (sheet_clearance).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from fsi.build.boxes import whole_spacings
from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters, dam_break_sound_speed
from fsi.run.measurements import FloorClearance, StructureLoad, SurfaceGauges
from fsi.run.scene import RunRecord, Scene, ScenarioEntry


@dataclass(frozen=True)
class LamppostConfig:
    particle_spacing_m: float = 0.015      # dp [m]
    end_time_s: float = 1.2                # [s]
    reservoir_length_m: float = 0.3        # dam-break column [m]
    reservoir_height_m: float = 0.15       # [m]
    promenade_length_m: float = 1.2        # dam to the far end [m]
    promenade_width_m: float = 0.21        # strip modelled, across the flow [m]
    balustrade_x_m: float = 0.6            # upstream face of the balustrade [m]
    balustrade_height_m: float = 0.09      # top of its rail [m]
    balustrade_posts: int = 2              # posts across the strip
    lamppost_x_m: float = 0.9              # lamppost axis [m]
    lamppost_diameter_m: float = 0.045     # [m]
    lamppost_height_m: float = 0.3         # [m]
    output_interval_s: float = 0.05
    sample_interval_s: float = 0.005
    artificial_viscosity_alpha: float = 0.1
    # mDBC with free-slip walls (fsi.sph.terms.mdbc): the sheet past the balustrade runs on the
    # floor (lowest water 0.45 dp above it; 1.85 dp, the DBC gap, with "dbc") and the post meets
    # the water at its own width, not widened by the gap (docs/scenarios.md); zero wall velocity
    # held the two-particle sheet back (the post took 0.28 N)
    wall_treatment: str = "mdbc"           # "dbc" or "mdbc"
    mdbc_slip: str = "free_slip"           # fixed mDBC walls' velocity: zero, free_slip, no_slip


def build(config: LamppostConfig = LamppostConfig()) -> Scene:
    dp = config.particle_spacing_m
    h0 = config.reservoir_height_m
    parameters = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=dam_break_sound_speed(h0),
                               artificial_viscosity_alpha=config.artificial_viscosity_alpha,
                               wall_treatment=config.wall_treatment, mdbc_slip=config.mdbc_slip)
    builder = CaseBuilder(parameters)
    half = 0.5 * whole_spacings(config.promenade_width_m, 2 * dp)
    top = whole_spacings(max(2 * h0, config.balustrade_height_m + 2 * dp), dp)
    length = whole_spacings(config.promenade_length_m, dp)
    builder.add_tank((0, -half, 0), (length, half, top))
    builder.add_fluid_block((0, -half, 0), (whole_spacings(config.reservoir_length_m, dp), half, h0))
    x0 = whole_spacings(config.balustrade_x_m, dp)
    rail_bottom = whole_spacings(config.balustrade_height_m, dp) - 2 * dp
    thickness = 2 * dp
    # posts evenly across the strip, the rail along their tops: one structure
    spacing = 2 * half / config.balustrade_posts
    for k in range(config.balustrade_posts):
        y = -half + (k + 0.5) * spacing
        y_low = whole_spacings(y + half - dp, dp) - half
        builder.add_boundary_block((x0, y_low, 0), (x0 + thickness, y_low + thickness, rail_bottom),
                                   name="balustrade")
    builder.add_boundary_block((x0, -half, rail_bottom), (x0 + thickness, half, rail_bottom + 2 * dp),
                               name="balustrade")
    post = trimesh.creation.cylinder(radius=0.5 * config.lamppost_diameter_m, height=config.lamppost_height_m,
                                     sections=64)
    post.apply_translation([config.lamppost_x_m, 0.0, 0.5 * config.lamppost_height_m])
    builder.add_structure(post, name="lamppost")
    case = builder.build("lamppost")
    base = (config.lamppost_x_m, 0.0, 0.0)
    lamppost = StructureLoad("lamppost_load", "lamppost", moment_point_m=base)
    balustrade = StructureLoad("balustrade_load", "balustrade", moment_point_m=(x0, 0.0, 0.0))
    in_front = SurfaceGauges.wave_gauge("lamppost_gauge", config.lamppost_x_m - config.lamppost_diameter_m - 2 * dp,
                                        0.0, top)
    # the sheet between the balustrade and the post, away from the side walls, once the bore is past
    sheet = FloorClearance("sheet_clearance", (x0 + 3 * dp, -half + 3 * dp, -0.5 * dp),
                           (config.lamppost_x_m - 0.5 * config.lamppost_diameter_m - 3 * dp, half - 3 * dp, top),
                           floor_z_m=0.0, after_s=0.4)

    def summarise(record: RunRecord) -> dict:
        series = record.series["lamppost_load"]
        force_x = series["force_n"][:, 0]
        finite = np.isfinite(force_x)
        peak = int(np.argmax(np.where(finite, np.abs(force_x), -1.0)))
        return {"lamppost_peak_force_time_s": float(series["time_s"][peak]),
                "lamppost_max_moment_at_base_nm": float(np.nanmax(np.abs(series["moment_nm"][:, 1])))}

    return Scene("lamppost", case, config, config.end_time_s, config.output_interval_s, config.sample_interval_s,
                 [lamppost, balustrade, in_front, sheet], summarise)


SCENARIO = ScenarioEntry("lamppost", "a dam-break bore through a balustrade against a lamppost on a promenade "
                         "(3D, seed Fig. 5)", LamppostConfig, build, dims=(3,))

if __name__ == "__main__":              # python scenarios/NAME.py [fsi run options]
    import sys

    from fsi.cli import main
    raise SystemExit(main(["run", __file__, *sys.argv[1:]]))
