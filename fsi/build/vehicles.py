"""Cars for 3D floods: a parametric car (or a user's mesh) with the mass,
centre of mass and inertia of its specification, the water that enters it,
and tyre-floor friction.

Geometry (full scale, the car's own frame: x forward from the rear bumper,
y across from the centreline, z up from the ground). Convex pieces that
overlap, so that both contact backends collide them exactly
(fsi.build.geometry.convex_parts) and the particles fill their union:
- the lower body, from the ground clearance to the beltline, its bottom
  corners chamfered and its top sloping down to the bonnet's front;
- the cabin (glasshouse), a four-sided prism from the beltline to the roof,
  narrower than the body (tumblehome);
- four tyre blocks, from the ground to a little into the lower body: the
  tyres' contact patches, so that the car stands on the floor where its
  wheels are and water flows under it between them.

Mass properties come from the specification, not from the hull: a closed
hull of a car's true mass (1,050 kg over about 8 m^3) would be a solid of
130 kg/m^3. Inertia from radii of gyration; the defaults are fractions of
the car's size typical of measured passenger cars (Heydinger et al. 1999,
"Measured vehicle inertial parameters - NHTSA's data through November 1998",
SAE 1999-01-1336: small cars have roll, pitch and yaw radii of about 0.34 of
their width and 0.31 and 0.32 of their length).

Buoyancy: the effective-volume model of Bayon, Valero & Franca (2023), the
UFD-stability model (github.com/davahue/UFD-stability, faux.get_fV): a car
displaces a fraction fV1 = 0.05 of its bounding box below its underfloor
(the wheels) and fV2 above it, the rest of its hull floods. fV2 = 0.5 in the
model's generic car; a car whose flotation depth is published gets the fV2
that floats it there (CarSpecification.flotation_depth_m). The SPH pushes
on the whole hull; the water that the model says enters it is added as its
weight (fsi.bodies.flooding), its level inside following the outside at
the fill time.

Scale: a car built at lab scale 1:s follows Froude similarity (lengths / s,
masses / s^3, inertias / s^5, times / sqrt(s)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh

from fsi.bodies.flooding import FloodedInterior
from fsi.bodies.types import MAX_FRICTION, MassProperties
from fsi.build.geometry import inside_mesh, require_volume
from fsi.build.solids import lattice_points
from fsi.config import ConfigError

#: UFD-stability's displaced fraction of the bounding box below the underfloor (the wheels)
UNDERFLOOR_DISPLACED_FRACTION = 0.05
#: and above it, for a car whose flotation depth is not known
GENERIC_DISPLACED_FRACTION = 0.5
#: tyre on a wet concrete or asphalt floor, sliding: 0.3, the coefficient of the
#: UFD-stability model (Bayon et al. 2023), from Smith et al. (2019) Fig. 11's tow-tank
#: tests of full-scale cars (a Yaris among them)
TYRE_FLOOR_FRICTION = 0.3


@dataclass(frozen=True)
class CarSpecification:
    """A car at full scale. Lengths [m] in the car's frame (x forward from
    the rear bumper, z up from the ground), mass [kg]. Defaults: a Toyota
    Yaris (XP90 hatchback, 2005-2011), the car of the full-scale tow-tank
    tests (Smith et al. 2017, WRL TR 2017/07: 1,050 kg) and of the
    UFD-stability verification (flotation at 0.58 m)."""

    name: str = "Toyota Yaris XP90"
    length_m: float = 3.75
    width_m: float = 1.695
    height_m: float = 1.53
    ground_clearance_m: float = 0.15            # ground to underfloor
    wheelbase_m: float = 2.46
    front_overhang_m: float = 0.77              # front bumper ahead of the front axle
    beltline_height_m: float = 0.95             # top of the lower body at the windscreen's base
    bonnet_front_height_m: float = 0.75         # top of the lower body at the front bumper
    #: the cabin's corners along x as fractions of the length from the rear:
    #: rear base, rear roof edge, front roof edge, windscreen base
    cabin_profile: tuple[float, float, float, float] = (0.03, 0.10, 0.55, 0.75)
    cabin_width_fraction: float = 0.88          # the glasshouse's width / the body's
    tyre_width_m: float = 0.185
    tyre_patch_length_m: float = 0.30           # the tyre block along x
    kerb_mass_kg: float = 1050.0
    centre_of_mass_height_m: float = 0.55
    #: 60 % of a front-engined car's weight on its front axle
    centre_of_mass_behind_front_axle_m: float = 0.98
    #: radii of gyration about the centre of mass as fractions of width (roll) and length
    #: (pitch, yaw), see the module docstring
    gyration_fractions: tuple[float, float, float] = (0.34, 0.31, 0.32)
    #: depth of still water [m] at which the car floats, published for this car (UFD-stability's
    #: Yaris: 0.5796 m); None: the model's generic displaced fraction GENERIC_DISPLACED_FRACTION
    flotation_depth_m: float | None = 0.58
    #: the leak's time constant [s] (fsi.bodies.flooding); 0: the inside level is the outside one,
    #: the static state the effective-volume model describes
    fill_time_s: float = 0.0
    friction: float = TYRE_FLOOR_FRICTION

    def __post_init__(self):
        for name in ("length_m", "width_m", "height_m", "ground_clearance_m", "wheelbase_m", "front_overhang_m",
                     "beltline_height_m", "bonnet_front_height_m", "tyre_width_m", "tyre_patch_length_m",
                     "kerb_mass_kg", "centre_of_mass_height_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"car {self.name!r}: {name} must be a positive number, got {value!r}")
        if not (self.ground_clearance_m < self.bonnet_front_height_m <= self.beltline_height_m < self.height_m):
            raise ConfigError(f"car {self.name!r}: ground clearance < bonnet front <= beltline < height, got "
                              f"{self.ground_clearance_m}, {self.bonnet_front_height_m}, {self.beltline_height_m}, "
                              f"{self.height_m} m")
        if self.front_overhang_m + self.wheelbase_m + 0.5 * self.tyre_patch_length_m > self.length_m:
            raise ConfigError(f"car {self.name!r}: front overhang + wheelbase is longer than the car")
        if not self.centre_of_mass_height_m < self.height_m:
            raise ConfigError(f"car {self.name!r}: the centre of mass is above the roof")
        if not 0 <= self.centre_of_mass_behind_front_axle_m <= self.wheelbase_m:
            raise ConfigError(f"car {self.name!r}: the centre of mass must lie between the axles")
        profile = self.cabin_profile
        if len(profile) != 4 or not all(0 <= a < b for a, b in zip(profile, profile[1:])) or profile[-1] > 1:
            raise ConfigError(f"car {self.name!r}: cabin_profile is four increasing fractions of the length")
        if not 0 < self.cabin_width_fraction <= 1:
            raise ConfigError(f"car {self.name!r}: cabin_width_fraction must be in (0, 1]")
        if 2 * self.tyre_width_m >= self.width_m:
            raise ConfigError(f"car {self.name!r}: two tyres are wider than the car")
        if len(self.gyration_fractions) != 3 or not all(f > 0 for f in self.gyration_fractions):
            raise ConfigError(f"car {self.name!r}: gyration_fractions are three positive numbers")
        if not 0 <= self.friction <= MAX_FRICTION:
            raise ConfigError(f"car {self.name!r}: friction must be in [0, {MAX_FRICTION:g}], got {self.friction!r}")
        if not self.fill_time_s >= 0:
            raise ConfigError(f"car {self.name!r}: fill_time_s must be >= 0")
        if self.flotation_depth_m is not None:
            fraction = self.displaced_fraction
            if not (self.ground_clearance_m < self.flotation_depth_m < self.height_m and 0 < fraction <= 1):
                raise ConfigError(f"car {self.name!r}: a flotation depth of {self.flotation_depth_m} m asks for "
                                  f"{fraction:.3g} of the box above the underfloor to displace water: it must lie "
                                  "between the ground clearance and the roof, and the fraction in (0, 1]")

    @property
    def rear_axle_x_m(self) -> float:
        return self.length_m - self.front_overhang_m - self.wheelbase_m

    @property
    def displaced_fraction(self) -> float:
        """UFD-stability's fV2: the fraction of the bounding box above the
        underfloor that keeps water out, from the flotation depth
        M = rho_w L W (fV1 c + fV2 (h_flot - c)) (fresh water), or the
        model's generic value."""
        if self.flotation_depth_m is None:
            return GENERIC_DISPLACED_FRACTION
        box_area = self.length_m * self.width_m
        below = UNDERFLOOR_DISPLACED_FRACTION * self.ground_clearance_m
        return (self.kerb_mass_kg / FRESH_WATER_KG_M3 / box_area - below) / (self.flotation_depth_m
                                                                             - self.ground_clearance_m)

    def model_flotation_depth_m(self, water_density_kg_m3: float = 998.0) -> float:
        """The depth [m] at which the effective-volume model floats this car."""
        box_area = self.length_m * self.width_m
        below = UNDERFLOOR_DISPLACED_FRACTION * self.ground_clearance_m
        return self.ground_clearance_m + (self.kerb_mass_kg / water_density_kg_m3 / box_area
                                          - below) / self.displaced_fraction


#: UFD-stability's water density [kg/m^3]
FRESH_WATER_KG_M3 = 998.0

TOYOTA_YARIS = CarSpecification()


def car_pieces(car: CarSpecification) -> list:
    """The car's convex pieces at full scale in its own frame (module docstring)."""
    length, width, clearance = car.length_m, car.width_m, car.ground_clearance_m
    belt, bonnet = car.beltline_height_m, car.bonnet_front_height_m
    chamfer = min(0.12, 0.3 * (bonnet - clearance))

    def top_of_lower_body(x):
        return belt + (bonnet - belt) * max(0.0, x - car.cabin_profile[3] * length) / (
            (1.0 - car.cabin_profile[3]) * length)

    def prism(profile_xz, half_width):
        return trimesh.convex.convex_hull([(x, y, z) for x, z in profile_xz for y in (-half_width, half_width)])

    lower = prism([(0.0, clearance + chamfer), (chamfer, clearance), (length - chamfer, clearance),
                   (length, clearance + chamfer), (length, bonnet), (car.cabin_profile[3] * length, belt),
                   (0.0, belt)], 0.5 * width)
    rear_base, rear_roof, front_roof, screen_base = (f * length for f in car.cabin_profile)
    sink = 0.05 * (belt - clearance)           # the cabin reaches into the lower body: one solid
    cabin = prism([(rear_base, top_of_lower_body(rear_base) - sink),
                   (screen_base, top_of_lower_body(screen_base) - sink),
                   (front_roof, car.height_m), (rear_roof, car.height_m)], 0.5 * width * car.cabin_width_fraction)
    tyres = []
    inset = 0.02 * width
    for axle in (car.rear_axle_x_m, car.length_m - car.front_overhang_m):
        for side in (-1.0, 1.0):
            outer = side * (0.5 * width - inset)
            inner = outer - side * car.tyre_width_m
            tyres.append(trimesh.creation.box(bounds=[
                (axle - 0.5 * car.tyre_patch_length_m, min(inner, outer), 0.0),
                (axle + 0.5 * car.tyre_patch_length_m, max(inner, outer), clearance + sink)]))
    return [lower, cabin, *tyres]


def car_mesh(car: CarSpecification = TOYOTA_YARIS) -> "trimesh.Trimesh":
    """The parametric car at full scale in its own frame: one mesh of
    overlapping convex pieces (fsi.build.geometry treats it as their union)."""
    return trimesh.util.concatenate(car_pieces(car))


def car_mass_properties(car: CarSpecification, placement: np.ndarray, scale: float) -> MassProperties:
    """Mass, centre of mass (world) and inertia (world axes) from the
    specification, for the car placed by `placement` (4 x 4, its frame in
    lab units to the world) at lab scale 1:scale."""
    mass = car.kerb_mass_kg / scale ** 3
    front_axle = car.length_m - car.front_overhang_m
    centre_car = np.array([front_axle - car.centre_of_mass_behind_front_axle_m, 0.0, car.centre_of_mass_height_m])
    centre = (placement @ np.append(centre_car, 1.0))[:3]
    roll, pitch, yaw = car.gyration_fractions
    radii = np.array([roll * car.width_m, pitch * car.length_m, yaw * car.length_m]) / scale
    rotation = placement[:3, :3] * scale
    return MassProperties(mass, centre, rotation @ np.diag(mass * radii ** 2) @ rotation.T)


def flooded_interior(car: CarSpecification, hull, placement: np.ndarray, centre_m: np.ndarray, scale: float,
                     gauge_offset_m: float) -> FloodedInterior:
    """The water table of the car (fsi.bodies.flooding) at lab scale: at
    each level h above its ground, the hull volume below h (hull: full scale,
    the car's frame) that the effective-volume model does not keep dry,
    V_hull(h) - L W (fV1 min(h, c) + fV2 max(h - c, 0)), never decreasing;
    gauges gauge_offset_m [m, lab] off the middle of each side."""
    heights, volumes, centroids = (_parametric_table(car) if hull is None else _water_table(car, hull))
    centre_car = np.linalg.solve(placement, np.append(centre_m, 1.0))[:3]      # full scale, car frame
    rotation = placement[:3, :3] * scale
    half_length, half_width = 0.5 * car.length_m / scale + gauge_offset_m, 0.5 * car.width_m / scale + gauge_offset_m
    middle = (0.5 * car.length_m - centre_car[0]) / scale
    gauges = np.array([(middle + half_length, 0.0), (middle - half_length, 0.0),
                       (middle, half_width), (middle, -half_width)]) @ rotation[:2, :2].T
    return FloodedInterior(
        heights_m=tuple(heights / scale), flooded_volume_m3=tuple(volumes / scale ** 3),
        centroid_body_m=tuple(map(tuple, ((centroids - centre_car) / scale) @ rotation.T)),
        ground_below_centre_m=centre_car[2] / scale,
        gauge_points_body_m=tuple(map(tuple, gauges)), fill_time_s=car.fill_time_s / math.sqrt(scale),
        source=f"UFD-stability effective volume (Bayon, Valero & Franca 2023), fV1 = "
               f"{UNDERFLOOR_DISPLACED_FRACTION}, fV2 = {car.displaced_fraction:.3f}")


@lru_cache(maxsize=16)
def _parametric_table(car: CarSpecification):
    """_water_table of the parametric car, once per specification."""
    return _water_table(car, car_mesh(car))


def _water_table(car: CarSpecification, hull, spacing_m=(0.04, 0.04, 0.01), step_m: float = 0.01):
    """(heights (K,), flooded volume (K,) m^3, its centroid (K, 3) m), full
    scale in the car's frame, every step_m up to the roof: the hull's union
    sampled at the centres of cells that tile its bounding box, about
    spacing_m each (a slice of overlapping pieces would count their overlaps
    twice; a lattice that does not tile the box misses a part of its edge
    cells: 1.2 % of the Yaris across at 2.5 cm)."""
    lower, upper = hull.bounds
    cells = np.maximum(1, np.ceil((upper - lower) / np.asarray(spacing_m) - 1e-9))
    spacing = (upper - lower) / cells
    points = lattice_points(lower, upper, spacing, 3, origin=lower)
    points = points[inside_mesh(hull, points)]
    cell = float(np.prod(spacing))
    heights = np.append(np.arange(0.0, car.height_m, step_m), car.height_m)
    box_area = car.length_m * car.width_m
    clearance, fraction = car.ground_clearance_m, car.displaced_fraction
    volumes, centroids = [], []
    for h in heights:
        below = points[points[:, 2] < h]
        kept_dry = box_area * (UNDERFLOOR_DISPLACED_FRACTION * min(h, clearance) + fraction * max(h - clearance, 0.0))
        volumes.append(max(0.0, len(below) * cell - kept_dry))
        centroids.append(below.mean(axis=0) if len(below) else np.array([0.5 * car.length_m, 0.0, 0.0]))
    return heights, np.maximum.accumulate(volumes), np.array(centroids)


def placement_matrix(rear_x_m: float, centre_y_m: float, ground_z_m: float, yaw_deg: float,
                     scale: float) -> np.ndarray:
    """4 x 4: the car's frame (full-scale metres) to the world (lab metres):
    scaled by 1/scale, turned by yaw about z, its rear bumper's centre on the
    ground at (rear_x_m, centre_y_m, ground_z_m)."""
    matrix = trimesh.transformations.rotation_matrix(math.radians(yaw_deg), [0, 0, 1]) @ np.diag(
        [1 / scale, 1 / scale, 1 / scale, 1.0])
    matrix[:3, 3] = (rear_x_m, centre_y_m, ground_z_m)
    return matrix


def add_car(builder, name: str, car: CarSpecification = TOYOTA_YARIS, rear_x_m: float = 0.0,
            centre_y_m: float = 0.0, ground_z_m: float = 0.0, yaw_deg: float = 0.0, scale: float = 1.0,
            mesh=None, asleep_until_wet: bool = False, restitution: float = 0.0, held_until_s: float = 0.0) -> int:
    """A car standing on the ground at z = ground_z_m (lab metres), its rear
    bumper's centre at (rear_x_m, centre_y_m), turned by yaw_deg about z, at
    lab scale 1:scale: particles filling its hull, the specification's mass
    properties, the flooding of its interior, tyre-floor friction, contact
    by the backend on its convex pieces. mesh: a user's closed hull at full
    scale in the car's frame (an STL or OBJ read with
    fsi.build.geometry.load_mesh) instead of the parametric one.
    asleep_until_wet, held_until_s: see RigidBodySpec. 3D only.
    Returns the body index."""
    if builder.parameters.dim != 3:
        raise ConfigError("add_car builds a 3D car; a 2D run takes a car's side profile (scenarios/car_park.py)")
    if not (math.isfinite(scale) and scale > 0):
        raise ConfigError(f"car {name!r}: scale must be positive, got {scale!r}")
    hull = car_mesh(car) if mesh is None else mesh
    require_volume(hull, f"car {name!r}'s mesh")
    if hull.bounds[0][2] < -1e-9 * car.height_m:
        raise ConfigError(f"car {name!r}'s mesh reaches below its ground (z = {hull.bounds[0][2]:.3g} m)")
    placement = placement_matrix(rear_x_m, centre_y_m, ground_z_m, yaw_deg, scale)
    placed = hull.copy()
    placed.apply_transform(placement)
    mass = car_mass_properties(car, placement, scale)
    interior = flooded_interior(car, mesh, placement, mass.centre_of_mass_m, scale,
                                builder.parameters.support_radius_m + builder.dp)
    index = builder.add_body(name, placed, mass=mass, filled=True, friction=car.friction, restitution=restitution,
                             asleep_until_wet=asleep_until_wet, held_until_s=held_until_s, flooding=interior,
                             contact_by_particles=False)
    builder.must_rest_on_floor(index)
    return index

