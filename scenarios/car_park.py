"""A flood wave enters a car park and washes the cars away (seed Fig. 6).

2D (x-z plane) at lab scale 1:20 (Froude similarity: lengths / 20, times and
speeds / sqrt(20), per-metre forces / 400). A dam break (the reservoir at
the left) sends a bore over the car park's floor; four small cars stand on
it, bumper to bumper gaps of about half a car length, in front of the back
wall of the car park. The cars float, are dragged, hit each other and the
wall; contact goes through the chosen rigid-body backend (and the DBC
repulsion between their particles).

The car: a Toyota Yaris (3.9 m long, 1.5 m high) as a side profile (a lower
body, bonnet, windscreen and cabin; the contact hull is its convex hull). A
2D car has no width, so its mass per metre is set so that it floats at the
Yaris's flotation depth, 0.58 m at full scale (UFD-stability model, Bayon et
al. 2023, in ufd_stability_model_car_limit_states.csv): its cabin floods, so
that depth, not its dry mass over its closed volume, is what holds it down.

The flood comes either from the dam break (inflow = "dam_break") or through
an inlet at the car park's entrance (inflow = "hydrograph", fsi.sph.open_boundary):
the depth and velocity a shallow-water flood model or a river gauge hands a
risk study, as a CSV of t [s], u [m/s], h [m] at lab scale
(hydrograph_file), or, without a file, a flood that rises smoothly over
inflow_rise_s to inflow_depth_full_m at inflow_velocity_full_m_s (full
scale) and then holds. The car park's back wall stays; the water fills it.

Per car the run reports the drift, the maximum speed, when it started to
move and what moved it (the flow, or another car already touching it), and
the local depth and velocity upstream of it at that moment, scaled to full
size and set against the vehicle stability criteria of Shand et al. (2011)
for a small passenger vehicle (stability.csv in the run directory). A car
that another car pushed has no upstream flow to judge (depth 0), so no
verdict.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass

import numpy as np

from fsi.build.boxes import whole_spacings
from fsi.build.case import CaseBuilder
from fsi.build.open_boundaries import thinnest_buffer_m
from fsi.config import ConfigError, SPHParameters, dam_break_sound_speed, require_positive
from fsi.build.geometry import polygon_prism
from fsi.run.measurements import BodyGaps, SurfaceGauges
from fsi.run.scene import RunRecord, Scene, ScenarioEntry
from fsi.sph.hydrograph import Hydrograph
from fsi.run.vehicle_stability import criteria_line, shand_criteria, shand_says_unstable

#: the car's side profile, (x / length, z / height) counter-clockwise
PROFILE = ((0.0, 0.05), (0.04, 0.0), (0.96, 0.0), (1.0, 0.05), (1.0, 0.5), (0.8, 0.56),
           (0.62, 1.0), (0.24, 1.0), (0.1, 0.58), (0.0, 0.55))


@dataclass(frozen=True)
class CarParkConfig:
    particle_spacing_m: float = 0.005          # dp [m] (lab scale)
    end_time_s: float = 2.5                    # [s] lab time
    scale: float = 20.0                        # full size / lab size [-]
    reservoir_length_m: float = 0.5            # the dam-break column [m]
    reservoir_height_m: float = 0.2            # [m]
    car_park_length_m: float = 2.5             # floor from the dam to the back wall [m]
    car_length_full_m: float = 3.9             # Toyota Yaris [m], full scale
    car_height_full_m: float = 1.5             # [m], full scale
    flotation_depth_full_m: float = 0.58       # Yaris, UFD-stability model [m], full scale
    car_front_positions_m: tuple[float, ...] = (0.95, 1.25, 1.55, 1.85)   # rear bumper x [m]
    friction: float = 0.5                      # tyre-floor Coulomb coefficient [-]
    output_interval_s: float = 0.05            # particle frames [s]
    sample_interval_s: float = 0.01            # instruments [s]
    artificial_viscosity_alpha: float = 0.05
    density_diffusion: str = "none"            # or "fourtakas", "molteni" (delta-SPH)
    filled_cars: bool = True                   # boundary particles through the whole car: no void for
                                               # fluid that a fast impact pushes through the DBC layers
    parked_until_wet: bool = True              # cars cost nothing until the water reaches them (fsi.bodies.coupling)
    inflow: str = "dam_break"                  # or "hydrograph": an inlet at x = 0 instead of the reservoir
    hydrograph_file: str = ""                  # CSV of t [s], u [m/s], h [m], lab scale; "" for the ramp below
    inflow_depth_full_m: float = 0.6           # the ramped flood's depth at the entrance [m], full scale
    inflow_velocity_full_m_s: float = 1.5      # and its velocity [m/s], full scale
    inflow_rise_s: float = 0.5                 # its rise from dry, half a cosine [s] lab time


def car_mesh(config: CarParkConfig, rear_x_m: float, dp: float):
    length = config.car_length_full_m / config.scale
    height = config.car_height_full_m / config.scale
    # one dp above the floor, so that no contact model starts loaded
    return polygon_prism([(rear_x_m + u * length, dp + w * height) for u, w in PROFILE])


def car_mass_per_metre(config: CarParkConfig, density_water_kg_m3: float) -> float:
    """[kg/m] the mass that floats at the flotation depth: rho_w L h_flot."""
    return density_water_kg_m3 * config.car_length_full_m / config.scale * config.flotation_depth_full_m / config.scale


@dataclass
class CarFlow:
    """Depth [m] and depth-averaged horizontal velocity [m/s] of the flow on
    the floor just upstream of each car (half a car length behind its rear
    bumper, where the approaching flow is not yet deflected by it)."""

    name: str
    car_length_m: float
    floor_z_m: float
    top_z_m: float

    def sample(self, simulation, cells):
        state = simulation.state
        dp = simulation.parameters.particle_spacing_m
        rears = []
        for body in range(simulation.coupling.body_count):
            on_body = (state.kind == 3) & (state.group == body)
            rears.append(state.position[on_body, 0].min() - 0.5 * dp)
        x = np.array(rears) - 0.5 * self.car_length_m
        gauges = SurfaceGauges(self.name, np.stack([x, np.zeros_like(x)], axis=1), self.floor_z_m, self.top_z_m)
        depth = gauges.sample(simulation, cells)["depth_m"]
        velocity = np.zeros(len(x))
        fluid = state.fluid
        for i, xi in enumerate(x):
            column = fluid & (np.abs(state.position[:, 0] - xi) <= dp) & (state.position[:, 2] <= self.floor_z_m + depth[i])
            velocity[i] = state.velocity[column, 0].mean() if column.any() else 0.0
        return {"gauge_x_m": x, "depth_m": depth, "velocity_m_s": velocity}

    def headline(self, series):
        return {}


def build(config: CarParkConfig = CarParkConfig()) -> Scene:
    require_positive(config, "car_park", "reservoir_length_m", "reservoir_height_m", "car_park_length_m", "scale",
                      "car_length_full_m", "car_height_full_m", "flotation_depth_full_m")
    if config.inflow not in ("dam_break", "hydrograph"):
        raise ConfigError(f"car_park: inflow is 'dam_break' or 'hydrograph', got {config.inflow!r}")
    dp = config.particle_spacing_m
    # whole spacings, so that any water level or dp builds (an ensemble varies them)
    h0 = whole_spacings(config.reservoir_height_m, dp)
    reservoir_length = whole_spacings(config.reservoir_length_m, dp)
    floor_length = whole_spacings(config.car_park_length_m, dp)
    flood = Hydrograph.scenario_flood(config, "car_park") if config.inflow == "hydrograph" else None
    if flood is not None:
        # the flood's own depth sets the walls and the sound speed (a dam break of that depth is the fastest it gets)
        h0 = whole_spacings(max(max(flood.depth_m), 2 * dp), dp)
    parameters = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=dam_break_sound_speed(h0),
                               artificial_viscosity_alpha=config.artificial_viscosity_alpha,
                               density_diffusion=config.density_diffusion)
    builder = CaseBuilder(parameters)
    if flood is None:
        builder.add_fluid_block((0, 0, 0), (reservoir_length, 0, h0))
        builder.add_tank((0, 0, 0), (floor_length, 0, 2 * h0))
    else:
        _flood_entrance(builder, parameters, flood, floor_length, 2 * h0)
    mass = car_mass_per_metre(config, parameters.reference_density_kg_m3)
    for i, x in enumerate(config.car_front_positions_m):
        builder.add_body(f"car{i}", car_mesh(config, x, dp), mass_kg=mass, friction=config.friction,
                         filled=config.filled_cars, asleep_until_wet=config.parked_until_wet)
    case = builder.build("car_park")
    length = config.car_length_full_m / config.scale
    gaps = BodyGaps("gaps")
    flow = CarFlow("car_flow", length, 0.0, 2 * h0)
    depth = SurfaceGauges.along("car_park_depth", reservoir_length, floor_length,
                                10 * dp, 0.0, 2 * h0)

    def summarise(record: RunRecord) -> dict:
        return _car_table(record, config, gaps, flow.name, floor_length)

    return Scene("car_park", case, config, config.end_time_s, config.output_interval_s, config.sample_interval_s,
                 [gaps, flow, depth], summarise)


def _flood_entrance(builder: CaseBuilder, parameters: SPHParameters, flood: Hydrograph, floor_length_m: float,
                    height_m: float) -> None:
    """An inlet at x < 0 feeding the car park, its floor run under the inlet
    and a back wall at floor_length_m (no left wall: the flood comes in
    there). A first column of water one dp wide at x = 0, one dp deep, so
    that the case has fluid at t = 0 (the inlet's level is its own)."""
    dp, layers = parameters.particle_spacing_m, parameters.wall_layers
    buffer = thinnest_buffer_m(parameters)
    builder.add_boundary_block((-2 * buffer, 0, -layers * dp), (floor_length_m + layers * dp, 0, 0))
    builder.add_boundary_block((floor_length_m, 0, 0), (floor_length_m + layers * dp, 0, height_m))
    builder.add_inlet((-buffer, 0, 0), (0, 0, height_m), "+x", velocity_m_s=flood, depth_m=flood)
    builder.add_fluid_block((0, 0, 0), (dp, 0, dp))


def _car_table(record: RunRecord, config: CarParkConfig, gaps: BodyGaps, flow_name: str,
               floor_length_m: float) -> dict:
    """Per car: drift, maximum speed, start of motion, and the flow at that
    moment against Shand et al. (2011); stability.csv in the run directory."""
    bodies = record.bodies
    if not bodies:
        return {}
    scale = config.scale
    length = config.car_length_full_m / scale
    limits = shand_criteria()
    time = bodies["time_s"]
    position = bodies["position_m"]
    speed = np.linalg.norm(bodies["linear_velocity_m_s"], axis=2)
    flow = record.series.get(flow_name)
    dp = record.case.parameters.particle_spacing_m
    rows = []
    for car in range(position.shape[1]):
        spec = record.case.bodies[car]
        # the front bumper's offset from the centre of mass (rotation ignored: the cars stay near level)
        front = spec.geometry.bounds[1, 0] - spec.mass.centre_of_mass_m[0]
        displacement = np.linalg.norm(position[:, car] - position[0, car], axis=1)
        # moving: displaced by 2 % of its length (well above the DBC settling, which is < dp / 10)
        moved = np.flatnonzero(displacement > 0.02 * length)
        moved_at = float(time[moved[0]]) if moved.size else float("nan")
        depth = velocity = float("nan")
        if flow is not None and moved.size:
            k = min(np.searchsorted(flow["time_s"], moved_at), len(flow["time_s"]) - 1)
            depth = float(flow["depth_m"][k, car])
            velocity = float(flow["velocity_m_s"][k, car])
        pushed = False
        gap_series = record.series.get("gaps")
        if gap_series is not None and moved.size:
            k = min(np.searchsorted(gap_series["time_s"], moved_at), len(gap_series["time_s"]) - 1)
            # in contact with another car when it started to move (a look a sample either side)
            window = gap_series["body_gap_m"][max(k - 1, 0):k + 2, car]
            pushed = bool(np.any(window <= gaps.contact_gap_dp * record.case.parameters.particle_spacing_m))
        depth_full, velocity_full = depth * scale, velocity * math.sqrt(scale)
        product = depth_full * abs(velocity_full)
        unstable = shand_says_unstable(depth_full, velocity_full, limits)
        rows.append({"car": f"car{car}", "drift_m": float(position[-1, car, 0] - position[0, car, 0]),
                     "drift_full_m": float(position[-1, car, 0] - position[0, car, 0]) * scale,
                     "max_speed_m_s": float(speed[:, car].max()),
                     "max_speed_full_m_s": float(speed[:, car].max()) * math.sqrt(scale),
                     "moved_at_s": moved_at, "moved_at_full_s": moved_at * math.sqrt(scale),
                     "moved_by": ("" if not moved.size else "another car" if pushed and not depth > 0
                                  else "the flow"),
                     "depth_full_m": depth_full, "velocity_full_m_s": velocity_full,
                     "depth_x_velocity_full_m2_s": product,
                     # the criteria judge a car in the flow; one pushed by another car has no verdict
                     "criterion_says_unstable": bool(unstable) if moved.size and depth > 0 else None,
                     "reached_back_wall": bool(position[:, car, 0].max() + front
                                               >= floor_length_m - gaps.contact_gap_dp * dp)})
    with open(record.run_dir / "stability.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    contacts = gaps.contacts(record.series["gaps"]) if "gaps" in record.series else []
    return {"cars_moved": sum(1 for r in rows if not math.isnan(r["moved_at_s"])),
            "max_drift_full_m": max(r["drift_full_m"] for r in rows),
            "max_car_speed_full_m_s": max(r["max_speed_full_m_s"] for r in rows),
            "car_pairs_in_contact": len(contacts),
            "cars_at_back_wall": sum(1 for r in rows if r["reached_back_wall"]),
            "first_car_contact_s": min((t for _, _, t in contacts), default=float("nan")),
            "criteria": criteria_line(limits),
            "cars": rows}


SCENARIO = ScenarioEntry("car_park", "a dam-break flood washes four cars (1:20, 2D) into each other and a wall "
                         "(seed Fig. 6)", CarParkConfig, build)

if __name__ == "__main__":              # python scenarios/NAME.py [fsi run options]
    import sys

    from fsi.cli import main
    raise SystemExit(main(["run", __file__, *sys.argv[1:]]))
