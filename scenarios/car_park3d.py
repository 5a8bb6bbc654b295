"""A flood enters a 3D car park and washes the cars away (seed Fig. 6).

Lab scale 1:20 (Froude similarity: lengths / 20, times and speeds /
sqrt(20), masses / 8000). A walled car park floor with columns in its
aisle and two rows of parked cars (three each by default: the parametric
Toyota Yaris of fsi.build.vehicles, 1,050 kg, floating at 0.58 m). The
flood comes in through the open entrance at x = 0: an inflow hydrograph
(inflow = "hydrograph", fsi.sph.open_boundary; a CSV of t [s], u [m/s],
h [m] at lab scale, or, without one, a flood that rises smoothly over
inflow_rise_s to inflow_depth_full_m at inflow_velocity_full_m_s), or a
dam break from a reservoir in front of the entrance (inflow = "dam_break").
The back wall stays; the water fills the car park.

The cars stand on their tyres with tyre-floor friction 0.3, their
interiors flood (fsi.bodies.flooding), they touch each other, the columns
and the walls through the rigid-body backend (--adapter builtin|pybullet,
both on the same convex pieces), and they cost nothing until the water
reaches them (parked_until_wet).

Per car (stability.csv in the run directory, and the summary): its track
and yaw, the time of first motion (displaced by 2 % of its length) with the
depth, speed and h v of the flow half a car length upstream of it at that
moment (full scale) and the verdict of Shand et al. (2011) for a small
passenger vehicle, its maximum speed, and its contacts: with which car,
column or wall, when, and the impulse (its momentum change over the
contact, which includes the fluid's share over the same time). A car that
another car pushed has no verdict.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace

import numpy as np

from fsi.build.boxes import whole_spacings
from fsi.build.case import CaseBuilder
from fsi.build.open_boundaries import thinnest_buffer_m
from fsi.build.vehicles import TOYOTA_YARIS, CarSpecification, add_car
from fsi.config import ConfigError, SPHParameters, dam_break_sound_speed, require_positive
from fsi.run.measurements import SurfaceGauges
from fsi.run.scene import RunRecord, Scene, ScenarioEntry
from fsi.run.vehicle_stability import criteria_line, shand_criteria, shand_says_unstable
from fsi.sph.hydrograph import Hydrograph
from fsi.sph.particles import ParticleKind

#: the car park's named solids that a car can hit (the floor is not one)
WALLS = ("back wall", "left wall", "right wall")


@dataclass(frozen=True)
class CarPark3DConfig:
    particle_spacing_m: float = 0.005          # dp [m], lab scale: 1.5 dp under a car (0.15 m full scale)
    end_time_s: float = 1.6                    # [s] lab time: about 34 min on 2 cores (both rows moved, a collision)
    scale: float = 20.0                        # full size / lab size [-]
    # the cars: the parametric Yaris (fsi.build.vehicles.TOYOTA_YARIS) with these of its figures
    car_kerb_mass_kg: float = 1050.0           # full scale
    car_flotation_depth_full_m: float = 0.58   # [m] the depth it floats at (its interior's flooding)
    car_fill_time_full_s: float = 0.0          # [s] full scale, the interior's leak time constant
    car_friction: float = 0.3                  # tyre-floor Coulomb coefficient [-]
    rows: int = 2                              # rows of parked cars across the flow
    cars_per_row: int = 3
    car_gap_full_m: float = 0.8                # between neighbouring cars of a row [m], full scale
    approach_full_m: float = 2.0               # entrance to the first row [m], full scale
    aisle_full_m: float = 3.0                  # between the rows [m], full scale
    back_full_m: float = 1.5                   # last row to the back wall [m], full scale
    side_full_m: float = 1.0                   # outer cars to the side walls [m], full scale
    column_size_full_m: float = 0.4            # square columns in the aisle [m], full scale
    columns: int = 2                           # between the cars of each row, in the aisle
    yaw_deg: tuple[float, ...] = ()            # each car's yaw [deg] (row by row); () all 0
    inflow: str = "hydrograph"                 # or "dam_break"
    hydrograph_file: str = ""                  # CSV of t [s], u [m/s], h [m], lab scale; "" for the ramp below
    inflow_depth_full_m: float = 0.9           # the ramped flood at the entrance [m], full scale
    inflow_velocity_full_m_s: float = 1.5      # [m/s], full scale
    inflow_rise_s: float = 0.5                 # [s] lab time
    reservoir_length_m: float = 0.3            # the dam break's reservoir [m], lab
    reservoir_height_m: float = 0.09           # [m], lab
    parked_until_wet: bool = True
    artificial_viscosity_alpha: float = 0.05
    output_interval_s: float = 0.05            # particle frames [s]
    sample_interval_s: float = 0.01            # instruments [s]


def car_of(config: CarPark3DConfig) -> CarSpecification:
    """The park's car: the Yaris with the config's mass, flotation depth, fill time and friction."""
    return replace(TOYOTA_YARIS, kerb_mass_kg=config.car_kerb_mass_kg,
                   flotation_depth_m=config.car_flotation_depth_full_m, fill_time_s=config.car_fill_time_full_s,
                   friction=config.car_friction)


def layout(config: CarPark3DConfig) -> dict:
    """Lab-scale geometry: the floor's length and width [m], each car's
    rear-bumper centre (x, y) and yaw, the columns' (lower, upper) corners."""
    s = config.scale
    car = car_of(config)
    length_car, width_car = car.length_m / s, car.width_m / s
    gap, side = config.car_gap_full_m / s, config.side_full_m / s
    width = 2 * side + config.cars_per_row * width_car + (config.cars_per_row - 1) * gap
    rows_x = [config.approach_full_m / s + r * (length_car + config.aisle_full_m / s) for r in range(config.rows)]
    length = rows_x[-1] + length_car + config.back_full_m / s
    yaws = list(config.yaw_deg) or [0.0] * (config.rows * config.cars_per_row)
    if len(yaws) != config.rows * config.cars_per_row:
        raise ConfigError(f"car_park3d: yaw_deg has {len(yaws)} angles for {config.rows * config.cars_per_row} cars")
    cars = [(x, side + (k + 0.5) * width_car + k * gap, yaws[r * config.cars_per_row + k])
            for r, x in enumerate(rows_x) for k in range(config.cars_per_row)]
    columns = []
    if config.rows > 1 and config.columns > 0:
        size = config.column_size_full_m / s
        x_middle = rows_x[0] + length_car + 0.5 * config.aisle_full_m / s
        for k in range(min(config.columns, config.cars_per_row - 1)):
            y_middle = side + (k + 1) * width_car + (k + 0.5) * gap
            columns.append(((x_middle - 0.5 * size, y_middle - 0.5 * size),
                            (x_middle + 0.5 * size, y_middle + 0.5 * size)))
    return {"length_m": length, "width_m": width, "cars": cars, "columns": columns}


def build(config: CarPark3DConfig = CarPark3DConfig()) -> Scene:
    require_positive(config, "car_park3d", "particle_spacing_m", "end_time_s", "scale", "rows", "cars_per_row",
                     "approach_full_m", "aisle_full_m", "back_full_m", "side_full_m", "column_size_full_m",
                     "output_interval_s", "sample_interval_s")
    if config.inflow not in ("hydrograph", "dam_break"):
        raise ConfigError(f"car_park3d: inflow is 'hydrograph' or 'dam_break', got {config.inflow!r}")
    dp = config.particle_spacing_m
    plan = layout(config)
    length, width = whole_spacings(plan["length_m"], dp), whole_spacings(plan["width_m"], dp)
    flood = Hydrograph.scenario_flood(config, "car_park3d") if config.inflow == "hydrograph" else None
    depth = max(flood.depth_m) if flood is not None else whole_spacings(config.reservoir_height_m, dp)
    car = car_of(config)
    wall_height = whole_spacings(max(2.0 * depth, car.height_m / config.scale), dp)
    parameters = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=dam_break_sound_speed(depth),
                               artificial_viscosity_alpha=config.artificial_viscosity_alpha)
    builder = CaseBuilder(parameters)
    layers = parameters.wall_layers
    thick = layers * dp
    front = -2 * thinnest_buffer_m(parameters) if flood is not None else -whole_spacings(config.reservoir_length_m, dp)
    builder.add_boundary_block((front, -thick, -thick), (length + thick, width + thick, 0), name="floor")
    builder.add_boundary_block((length, 0, 0), (length + thick, width, wall_height), name="back wall")
    builder.add_boundary_block((front, -thick, 0), (length + thick, 0, wall_height), name="left wall")
    builder.add_boundary_block((front, width, 0), (length + thick, width + thick, wall_height), name="right wall")
    if flood is not None:
        buffer = thinnest_buffer_m(parameters)
        builder.add_inlet((-buffer, 0, 0), (0, width, wall_height), "+x", velocity_m_s=flood, depth_m=flood)
        builder.add_fluid_block((0, 0, 0), (dp, width, dp))       # the case needs fluid at t = 0
    else:
        builder.add_boundary_block((front - thick, 0, 0), (front, width, wall_height), name="reservoir wall")
        builder.add_fluid_block((front, 0, 0), (0, width, depth))
    for k, (low, high) in enumerate(plan["columns"]):
        builder.add_boundary_block((*low, 0), (*high, wall_height), name=f"column {k}")
    for k, (x, y, yaw) in enumerate(plan["cars"]):
        add_car(builder, f"car{k}", car, rear_x_m=x, centre_y_m=y, yaw_deg=yaw, scale=config.scale,
                asleep_until_wet=config.parked_until_wet)
    case = builder.build("car_park3d")
    solids = (*WALLS, *(f"column {k}" for k in range(len(plan["columns"]))))
    contacts = CarContacts("contacts", solids)
    flow = CarFlow3D("car_flow", car.length_m / config.scale, 2 * depth)
    gauges = SurfaceGauges.along("car_park_depth", 0.5 * dp, length - dp, length / 12, 0.0, 2 * depth,
                                 y_m=0.5 * width)

    def summarise(record: RunRecord) -> dict:
        return car_table(record, config, contacts)

    return Scene("car_park3d", case, config, config.end_time_s, config.output_interval_s, config.sample_interval_s,
                 [contacts, flow, gauges], summarise)


class CarContacts:
    """Gaps [m] between each car's particles and every other car's, and each
    named solid's (walls and columns): the nearest pair less dp. A gap of
    at most contact_gap_dp x dp is contact.

    car_gap_m (B, B), solid_gap_m (B, S) in the order of `solids`; inf where
    their bounding boxes are more than a few dp apart (not computed)."""

    def __init__(self, name: str, solids: tuple[str, ...], contact_gap_dp: float = 1.0):
        self.name, self.solids, self.contact_gap_dp = name, tuple(solids), contact_gap_dp
        self._trees = None

    def sample(self, simulation, cells) -> dict[str, np.ndarray]:
        from scipy.spatial import cKDTree
        state = simulation.state
        dp = simulation.parameters.particle_spacing_m
        count = simulation.coupling.body_count
        if self._trees is None:                       # the solids do not move
            self._trees, self._boxes = [], []
            for solid in self.solids:
                points = state.position[np.isin(state.identity, simulation.case.structures[solid])]
                self._trees.append(cKDTree(points))
                self._boxes.append((points.min(axis=0), points.max(axis=0)))
        body = state.kind == ParticleKind.BODY_BOUNDARY
        cars = [state.position[body & (state.group == i)] for i in range(count)]
        boxes = [(points.min(axis=0), points.max(axis=0)) for points in cars]
        reach = (self.contact_gap_dp + 2.0) * dp          # farther apart than this: not computed (inf)

        def near(a, b):
            return bool(np.all(a[0] <= b[1] + reach) and np.all(b[0] <= a[1] + reach))

        car_gap = np.full((count, count), np.inf)
        solid_gap = np.full((count, len(self.solids)), np.inf)
        for i in range(count):
            for j in range(i + 1, count):
                if near(boxes[i], boxes[j]):
                    car_gap[i, j] = car_gap[j, i] = cKDTree(cars[j]).query(cars[i], k=1)[0].min() - dp
            for k, tree in enumerate(self._trees):
                if near(boxes[i], self._boxes[k]):
                    solid_gap[i, k] = tree.query(cars[i], k=1)[0].min() - dp
        return {"car_gap_m": car_gap, "solid_gap_m": solid_gap}

    def headline(self, series) -> dict:
        return {}


class CarFlow3D:
    """Depth [m] and horizontal speed [m/s] of the flow half a car length
    upstream (-x, against the flood) of each car's rearmost particle, on its
    centreline: depth by a wave gauge (fsi.run.measurements.SurfaceGauges),
    speed as the mean horizontal velocity of the fluid within dp of that line
    below the surface."""

    def __init__(self, name: str, car_length_m: float, top_z_m: float):
        self.name, self.car_length_m, self.top_z_m = name, car_length_m, top_z_m

    def sample(self, simulation, cells) -> dict[str, np.ndarray]:
        state = simulation.state
        dp = simulation.parameters.particle_spacing_m
        points = []
        for i, body in enumerate(simulation.coupling.states):
            on_car = (state.kind == ParticleKind.BODY_BOUNDARY) & (state.group == i)
            points.append((state.position[on_car, 0].min() - 0.5 * self.car_length_m, body.position_m[1]))
        points = np.array(points)
        depth = SurfaceGauges(self.name, points, 0.0, self.top_z_m).sample(simulation, cells)["depth_m"]
        speed = np.zeros(len(points))
        fluid = state.fluid
        for i, (x, y) in enumerate(points):
            near = fluid & (np.hypot(state.position[:, 0] - x, state.position[:, 1] - y) <= dp) \
                & (state.position[:, 2] <= depth[i])
            if near.any():
                speed[i] = float(np.linalg.norm(state.velocity[near, :2].mean(axis=0)))
        return {"gauge_xy_m": points, "depth_m": depth, "speed_m_s": speed}

    def headline(self, series) -> dict:
        return {}


def _yaw_deg(q: np.ndarray) -> np.ndarray:
    """Rotation about z [deg] of quaternions (..., 4) (w, x, y, z)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def _episodes(touching: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample index of each run of True."""
    edges = np.diff(np.concatenate([[0], touching.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def car_table(record: RunRecord, config: CarPark3DConfig, contacts: CarContacts) -> dict:
    """Per car: track, yaw, first motion and the flow then, against Shand et
    al. (2011), maximum speed and contacts; stability.csv in the run directory."""
    bodies = record.bodies
    if not bodies:
        return {}
    scale, root = config.scale, math.sqrt(config.scale)
    limits = shand_criteria()
    time = bodies["time_s"]
    position = bodies["position_m"]
    velocity = bodies["linear_velocity_m_s"]
    yaw = _yaw_deg(bodies["orientation_wxyz"])
    speed = np.linalg.norm(velocity, axis=2)
    flow = record.series.get("car_flow")
    gaps = record.series.get(contacts.name)
    dp = record.case.parameters.particle_spacing_m
    limit = contacts.contact_gap_dp * dp
    length = TOYOTA_YARIS.length_m / scale
    rows, episodes = [], []
    for car in range(position.shape[1]):
        mass_full = record.case.bodies[car].mass.mass_kg * scale ** 3
        displacement = np.linalg.norm(position[:, car, :2] - position[0, car, :2], axis=1)
        moved = np.flatnonzero(displacement > 0.02 * length)
        moved_at = float(time[moved[0]]) if moved.size else math.nan
        depth = flow_speed = math.nan
        pushed = False
        if moved.size and flow is not None:
            k = min(np.searchsorted(flow["time_s"], moved_at), len(flow["time_s"]) - 1)
            depth, flow_speed = float(flow["depth_m"][k, car]), float(flow["speed_m_s"][k, car])
        if moved.size and gaps is not None:
            k = min(np.searchsorted(gaps["time_s"], moved_at), len(gaps["time_s"]) - 1)
            pushed = bool(np.any(gaps["car_gap_m"][max(k - 1, 0):k + 2, car] <= limit))
        car_contacts = []
        if gaps is not None:
            others = [(f"car{j}", gaps["car_gap_m"][:, car, j]) for j in range(position.shape[1]) if j != car]
            others += [(solid, gaps["solid_gap_m"][:, car, k]) for k, solid in enumerate(contacts.solids)]
            for other, gap in others:
                for first, last in _episodes(gap <= limit):
                    before = np.searchsorted(time, gaps["time_s"][max(first - 1, 0)])
                    after = min(np.searchsorted(time, gaps["time_s"][min(last + 1, len(gap) - 1)]), len(time) - 1)
                    impulse = mass_full * float(np.linalg.norm(velocity[after, car] - velocity[before, car])) * root
                    car_contacts.append({"with": other, "at_full_s": float(gaps["time_s"][first]) * root,
                                         "impulse_full_n_s": impulse})
        episodes += [(f"car{car}", c) for c in car_contacts]
        depth_full, speed_full = depth * scale, flow_speed * root
        judged = bool(moved.size) and depth > 0 and not pushed
        rows.append({"car": f"car{car}",
                     "drift_full_m": float(displacement[-1]) * scale,
                     "yaw_change_deg": float(yaw[-1, car] - yaw[0, car]),
                     "max_speed_full_m_s": float(speed[:, car].max()) * root,
                     "moved_at_full_s": moved_at * root,
                     "moved_by": "" if not moved.size else "another car" if pushed else "the flow",
                     "depth_full_m": depth_full, "speed_full_m_s": speed_full,
                     "depth_x_speed_full_m2_s": depth_full * speed_full,
                     "criterion_says_unstable": shand_says_unstable(depth_full, speed_full, limits) if judged else None,
                     "contacts": len(car_contacts),
                     "contacts_with": ";".join(sorted({c["with"] for c in car_contacts})),
                     "largest_impulse_full_n_s": max((c["impulse_full_n_s"] for c in car_contacts), default=0.0)})
    if record.run_dir is not None:
        with open(record.run_dir / "stability.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return {"cars_moved": sum(1 for r in rows if not math.isnan(r["moved_at_full_s"])),
            "max_drift_full_m": max(r["drift_full_m"] for r in rows),
            "max_car_speed_full_m_s": max(r["max_speed_full_m_s"] for r in rows),
            "car_contacts": sum(1 for _, c in episodes if c["with"].startswith("car")) // 2,
            "column_or_wall_contacts": sum(1 for _, c in episodes if not c["with"].startswith("car")),
            "criteria": criteria_line(limits),
            "cars": rows,
            "contacts": [{"car": car, **c} for car, c in episodes]}


SCENARIO = ScenarioEntry("car_park3d", "a flood enters a 3D car park (1:20) and floats, slides and turns two rows of "
                         "cars into each other and the columns (seed Fig. 6)", CarPark3DConfig, build, dims=(3,))

if __name__ == "__main__":              # python scenarios/NAME.py [fsi run options]
    import sys

    from fsi.cli import main
    raise SystemExit(main(["run", __file__, *sys.argv[1:]]))
