"""3D cars (fsi.build.vehicles) and the water that enters them
(fsi.bodies.flooding): geometry, mass properties from the specification,
the effective-volume table, bad input, and dry contact on both backends."""
import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from fsi.bodies.backends import available_backends, make_adapter
from fsi.bodies.flooding import FloodedInterior, flooding_wrench, next_inside_level, outside_level
from fsi.bodies.types import BodyState, RigidBodySpec, Wrench
from fsi.build.case import CaseBuilder
from fsi.build.geometry import convex_parts, inside_mesh
from fsi.build.solids import lattice_points, solid_particles
from fsi.build.vehicles import (TOYOTA_YARIS, CarSpecification, add_car, car_mass_properties, car_mesh,
                                flooded_interior, placement_matrix)
from fsi.config import ConfigError, SPHParameters

BACKENDS = [pytest.param(name, marks=pytest.mark.skipif(name not in available_backends(), reason=f"{name} not installed"))
            for name in ("builtin", "pybullet")]
SCALE = 20.0


def test_the_parametric_car_is_closed_convex_pieces_that_stand_on_its_tyres():
    mesh = car_mesh(TOYOTA_YARIS)
    assert mesh.is_watertight
    parts, description = convex_parts(mesh)
    assert len(parts) == 6, description                    # lower body, cabin, four tyres
    lower, upper = mesh.bounds
    assert upper == pytest.approx((TOYOTA_YARIS.length_m, 0.5 * TOYOTA_YARIS.width_m, TOYOTA_YARIS.height_m))
    assert lower[2] == 0.0
    # only the tyres reach below the underfloor: water passes under the car between them
    under = np.array([[1.2, 0.0, 0.5 * TOYOTA_YARIS.ground_clearance_m]])
    assert not inside_mesh(mesh, under)[0]


def test_particles_fill_the_union_of_overlapping_and_touching_pieces():
    """One ray test through a mesh of two pieces sharing a face counts the
    points along it wrong (half of a two-box car's particles were lost)."""
    dp = 0.01
    left = trimesh.creation.box(bounds=[(0, 0, 0), (0.1, 0.1, 0.1)])
    right = trimesh.creation.box(bounds=[(0.1, 0, 0), (0.2, 0.1, 0.1)])      # touching along x = 0.1
    overlapping = trimesh.creation.box(bounds=[(0.05, 0, 0), (0.2, 0.1, 0.1)])
    for second in (right, overlapping):
        points, _ = solid_particles(trimesh.util.concatenate([left, second]), dp, 3, None)
        assert len(points) == 20 * 10 * 10


def test_mass_properties_come_from_the_specification_at_froude_scale():
    car = TOYOTA_YARIS
    placement = placement_matrix(1.0, 0.5, 0.02, 90.0, SCALE)
    mass = car_mass_properties(car, placement, SCALE)
    assert mass.mass_kg == pytest.approx(car.kerb_mass_kg / SCALE ** 3)
    assert mass.centre_of_mass_m[2] == pytest.approx(0.02 + car.centre_of_mass_height_m / SCALE)
    # turned by 90 degrees: the car's length lies along y, so does its centre's offset from the rear bumper
    offset = car.length_m - car.front_overhang_m - car.centre_of_mass_behind_front_axle_m
    assert mass.centre_of_mass_m[:2] == pytest.approx((1.0, 0.5 + offset / SCALE))
    roll = mass.mass_kg * (car.gyration_fractions[0] * car.width_m / SCALE) ** 2
    assert mass.inertia_kg_m2[1, 1] == pytest.approx(roll)             # the car's roll axis is now y
    # a closed hull of the true mass would be a solid of about 150 kg/m^3
    assert car.kerb_mass_kg / car_mesh(car).volume < 200


def test_the_flooding_table_floats_the_car_at_its_flotation_depth():
    """Still water, inside level = outside: the hull keeps out V_hull - V_in,
    which is the car's mass of water at its flotation depth and less below."""
    car = TOYOTA_YARIS
    placement = placement_matrix(0.0, 0.0, 0.0, 0.0, 1.0)
    mass = car_mass_properties(car, placement, 1.0)
    hull = car_mesh(car)
    interior = flooded_interior(car, None, placement, mass.centre_of_mass_m, 1.0, 0.1)

    spacing = (hull.bounds[1] - hull.bounds[0]) / (250, 113, 306)       # cells of 15 x 15 x 5 mm that tile its box
    points = lattice_points(*hull.bounds, spacing, 3, origin=hull.bounds[0])
    points = points[inside_mesh(hull, points)]                   # the pieces' union, finer than the table's

    def displaced(h):
        return np.count_nonzero(points[:, 2] < h) * np.prod(spacing) - interior.water_inside(h)[0]

    lift = [998.0 * displaced(h) for h in (0.4, car.flotation_depth_m)]
    assert lift[0] < 0.85 * car.kerb_mass_kg
    assert lift[1] == pytest.approx(car.kerb_mass_kg, rel=0.02)
    assert car.model_flotation_depth_m() == pytest.approx(car.flotation_depth_m)
    # the model's generic car (fV2 = 0.5) floats lower
    assert replace(car, flotation_depth_m=None).model_flotation_depth_m() < 0.5


def test_the_inside_level_follows_the_outside_at_the_fill_time_and_weighs_down():
    interior = FloodedInterior(heights_m=(0.0, 1.0), flooded_volume_m3=(0.0, 2.0),
                               centroid_body_m=((0.0, 0.0, -0.5), (1.0, 0.0, 0.0)), ground_below_centre_m=0.5,
                               gauge_points_body_m=((2.0, 0.0), (-2.0, 0.0), (0.0, 1.0)), fill_time_s=2.0)
    level = 0.0
    for _ in range(100):
        level = next_inside_level(interior, level, 0.8, 0.01)
    assert level == pytest.approx(0.8 * (1 - math.exp(-0.5)), rel=1e-9)
    force, torque = flooding_wrench(interior, 0.5, np.eye(3), 1000.0, np.array([0, 0, -9.81]))
    assert force == pytest.approx((0, 0, -9810.0))
    assert torque == pytest.approx((0, 0.5 * 9810.0, 0))                   # centroid 0.5 m ahead: nose down
    # one dry gauge (NaN) and one in a splash do not set the level: the median of the others
    assert outside_level(interior, np.array([np.nan, 1.30, 1.31, 3.0]), 1.0) == pytest.approx(0.81)
    assert outside_level(interior, np.array([np.nan, np.nan]), 1.0) == 0.0


@pytest.mark.parametrize("change, message", [
    (dict(friction=3.0), "friction"), (dict(kerb_mass_kg=0.0), "kerb_mass_kg"),
    (dict(flotation_depth_m=0.1), "flotation depth"), (dict(wheelbase_m=4.0), "wheelbase"),
    (dict(centre_of_mass_height_m=2.0), "centre of mass")])
def test_a_bad_car_specification_is_refused_naming_its_field(change, message):
    with pytest.raises(ConfigError, match=message):
        replace(TOYOTA_YARIS, **change)


def test_a_car_mesh_that_is_not_closed_or_a_car_in_2d_is_refused():
    builder = CaseBuilder(SPHParameters(dim=3, particle_spacing_m=0.01, sound_speed_m_s=10.0))
    open_mesh = trimesh.creation.box(extents=(3.9, 1.7, 1.5))
    open_mesh.update_faces(np.arange(len(open_mesh.faces) - 1))
    with pytest.raises(ConfigError, match="not watertight"):
        add_car(builder, "car", mesh=open_mesh, scale=SCALE)
    with pytest.raises(ConfigError, match="3D car"):
        add_car(CaseBuilder(SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=10.0)), "car", scale=SCALE)


def car_spec(name, rear_x, velocity=(0.0, 0.0, 0.0), friction=None, yaw_deg=0.0, y=0.0):
    car = TOYOTA_YARIS
    placement = placement_matrix(rear_x, y, 0.0, yaw_deg, 1.0)
    mesh = car_mesh(car)
    mesh.apply_transform(placement)
    mass = car_mass_properties(car, placement, 1.0)
    return RigidBodySpec(name, mass, BodyState(mass.centre_of_mass_m, linear_velocity_m_s=velocity), geometry=mesh,
                         friction=car.friction if friction is None else friction, contact_by_particles=False)


def floor_slab():
    return trimesh.creation.box(bounds=[(-20, -5, -0.3), (20, 5, 0.0)])


def travel_under_push(backend, push_n, t_end=1.0, dt=1e-3):
    adapter = make_adapter(backend)
    adapter.add_static("floor", floor_slab())
    adapter.add_body(car_spec("car", 0.0))
    for _ in range(int(0.2 / dt)):                              # settle onto the tyres
        adapter.apply_wrench(0, Wrench.zero())
        adapter.step(dt)
    start = adapter.state(0).position_m.copy()
    for _ in range(int(t_end / dt)):
        adapter.apply_wrench(0, Wrench(np.array([push_n, 0.0, 0.0]), np.zeros(3)))
        adapter.step(dt)
    return adapter.state(0).position_m - start


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_car_on_a_dry_floor_slides_only_under_more_than_mu_m_g(backend):
    weight = TOYOTA_YARIS.kerb_mass_kg * 9.81
    limit = TOYOTA_YARIS.friction * weight
    held = travel_under_push(backend, 0.8 * limit)
    assert abs(held[0]) < 2e-3                                   # stuck: under 2 mm in 1 s
    pushed = travel_under_push(backend, 1.3 * limit)
    expected = 0.5 * (0.3 * limit / TOYOTA_YARIS.kerb_mass_kg) * 1.0 ** 2
    assert pushed[0] == pytest.approx(expected, rel=0.1)         # slides with mu m g against it
    assert abs(pushed[2]) < 5e-3                                 # on its tyres, not launched


@pytest.mark.parametrize("backend", BACKENDS)
def test_two_cars_pushed_together_touch_and_part_with_momentum_conserved(backend):
    """Side by side on no floor (no gravity, no friction), the left car moving
    at 1 m/s into the right one's flank."""
    adapter = make_adapter(backend, gravity_m_s2=(0.0, 0.0, 0.0))
    adapter.add_body(car_spec("left", 0.0, velocity=(0.0, 1.0, 0.0), friction=0.0, y=-1.0))
    adapter.add_body(car_spec("right", 0.0, friction=0.0, y=1.0))
    touched = False
    for _ in range(1500):
        for i in range(2):
            adapter.apply_wrench(i, Wrench.zero())
        adapter.step(1e-3)
        gap = adapter.state(1).position_m[1] - adapter.state(0).position_m[1] - TOYOTA_YARIS.width_m
        touched |= gap < 1e-3
    left, right = adapter.state(0), adapter.state(1)
    momentum = TOYOTA_YARIS.kerb_mass_kg * (left.linear_velocity_m_s + right.linear_velocity_m_s)
    assert touched
    assert right.position_m[1] - left.position_m[1] > TOYOTA_YARIS.width_m       # parted again
    assert np.linalg.norm(momentum - (0.0, TOYOTA_YARIS.kerb_mass_kg, 0.0)) < 0.02 * TOYOTA_YARIS.kerb_mass_kg


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_parked_car_woken_on_its_tyres_is_not_launched(backend):
    """Held (asleep until wet) on the floor, then released: it settles on its
    tyres by less than a millimetre and never moves faster than 1 cm/s."""
    adapter = make_adapter(backend)
    adapter.add_static("floor", floor_slab())
    adapter.add_body(car_spec("car", 0.0))
    adapter.set_held(0, True)
    for _ in range(20):
        adapter.apply_wrench(0, Wrench.zero())
        adapter.step(1e-3)
    adapter.set_held(0, False)
    start = adapter.state(0).position_m.copy()
    fastest = 0.0
    for _ in range(500):
        adapter.apply_wrench(0, Wrench.zero())
        adapter.step(1e-3)
        fastest = max(fastest, float(np.linalg.norm(adapter.state(0).linear_velocity_m_s)))
    assert fastest < 0.01
    assert np.linalg.norm(adapter.state(0).position_m - start) < 1e-3


def test_a_coarse_car_in_still_water_is_lifted_as_its_flotation_depth_says(tmp_path):
    """At 0.45 m of water (full scale, 1:20, two particles under the car) the
    fluid's lift (with the pressure the floor's particles carry under it)
    less the weight of the water inside is what the effective-volume model
    says, within 15 % of the flotation depth it implies:
    h_float = h + (m g - lift) / (rho g L W fV2). The run's file plots the
    car's track seen from above."""
    from fsi.run.measurements import Recorder
    from fsi.run.plots import plot_run
    from fsi.run.runner import run_scene
    from fsi.run.scene import Scene
    car, scale, dp = TOYOTA_YARIS, SCALE, 0.00375
    margin = 0.02
    length, width = car.length_m / scale + 2 * margin, car.width_m / scale + 2 * margin
    depth = 0.45 / scale
    builder = CaseBuilder(SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=10 * math.sqrt(2 * 9.81 * 0.05),
                                        artificial_viscosity_alpha=0.1))
    builder.add_fluid_block((0, 0, 0), (length, width, depth))
    builder.add_tank((0, 0, 0), (length, width, depth + 0.03))
    add_car(builder, "car", car, rear_x_m=margin, centre_y_m=0.5 * width, scale=scale)
    case = builder.build("car_in_still_water")

    def lift(simulation):
        coupling = simulation.coupling
        return {"lift_n": float(coupling.last_forces[0, 2] + coupling.last_contact_forces[0, 2]
                                + coupling.last_flooding_forces[0, 2])}

    recorder = Recorder(lift, interval_s=0.002)
    run_scene(Scene("car_in_still_water", case, None, 0.03, 0.015, 0.005, recorder=recorder), tmp_path / "run")
    lift = recorder.column("lift_n")[1:]
    assert len(lift) > 5, "the run recorded nothing"
    weight = case.bodies[0].mass.mass_kg * 9.81
    slope = 1000.0 * 9.81 * (car.length_m * car.width_m / scale ** 2) * car.displaced_fraction
    floats_at = (depth + (weight - np.mean(lift[len(lift) // 2:])) / slope) * scale
    assert floats_at == pytest.approx(car.flotation_depth_m, rel=0.15)
    assert tmp_path / "run" / "tracks.png" in plot_run(tmp_path / "run")


def parked(cars, ground_z=0.0, dp=0.0075, column=None):
    """A floor 0.5 x 0.3 m (lab) with cars at (rear x, centre y) at 1:20; a
    column (lower, upper) where given; built."""
    builder = CaseBuilder(SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=10.0))
    builder.add_boundary_block((0, 0, -3 * dp), (0.5, 0.3, 0.0))
    builder.add_fluid_block((0, 0, 0), (0.05, 0.3, 2 * dp))
    if column is not None:
        builder.add_boundary_block(*column, name="column")
    for k, (x, y) in enumerate(cars):
        add_car(builder, f"car{k}", rear_x_m=x, centre_y_m=y, ground_z_m=ground_z, scale=SCALE)
    return builder.build("parked")


def test_cars_that_overlap_a_car_or_a_column_or_stand_in_the_air_are_refused_at_build():
    assert len(parked([(0.1, 0.1), (0.1, 0.2)]).bodies) == 2              # side by side, clear of each other
    with pytest.raises(ConfigError, match="body 'car0' overlaps body 'car1'"):
        parked([(0.1, 0.1), (0.15, 0.12)])
    with pytest.raises(ConfigError, match="overlaps column"):
        parked([(0.1, 0.1)], column=((0.15, 0.08, 0.0), (0.17, 0.1, 0.05)))
    with pytest.raises(ConfigError, match="starts in the air"):
        parked([(0.1, 0.1)], ground_z=0.02)


def test_car_flotation_reads_the_level_at_which_the_wheels_leave_the_floor():
    """A record whose car lifts off once the level passes 0.6 m (full
    scale) and then keeps a draft of 0.6 m: the flotation depth is 0.6 m,
    not the level when the lift is large."""
    from types import SimpleNamespace
    from fsi.validation.car_flotation import CarFlotation, CarFlotationConfig
    config = CarFlotationConfig()
    t = np.linspace(0.0, config.end_time_s, 321)
    level_full = 0.3 + 0.55 * np.minimum(t / config.rise_time_s, 1.0)
    lift_full = np.maximum(level_full - 0.6, 0.0)
    columns = {"time_s": t, "level_m": level_full / config.scale, "car_z_m": 0.02 + lift_full / config.scale,
               "car_x_m": np.zeros_like(t), "car_y_m": np.zeros_like(t)}
    verdict = CarFlotation(config).judge(SimpleNamespace(recorder=SimpleNamespace(column=columns.__getitem__)))
    assert verdict.metrics["flotation_depth_full_m"] == pytest.approx(0.6 + config.lift_threshold_full_m, abs=0.005)
    assert verdict.metrics["floating_draft_full_m"] == pytest.approx(0.6, abs=1e-6)
    assert verdict.passed            # |0.605 - 0.58| / 0.58 = 0.043


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_car_under_water_driven_into_a_column_stops_at_its_face(backend):
    """1:20, water 0.4 m deep (full scale), a car moving at 0.3 m/s (lab)
    towards a column 5 mm ahead of its nose: the backend's contact stops it
    at the column's face (within 1 mm), no particle of the car gets into
    the column, and it is not launched (its centre stays within 1 mm of
    its height)."""
    from fsi.sph.particles import ParticleKind
    from fsi.system import Simulation
    dp = 0.0075
    length, width, depth = 0.4, 0.2, 0.4 / SCALE
    builder = CaseBuilder(SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=10.0,
                                        artificial_viscosity_alpha=0.1))
    builder.add_fluid_block((0, 0, 0), (length, width, depth))
    builder.add_tank((0, 0, 0), (length, width, depth + 0.03))
    nose = 0.05 + TOYOTA_YARIS.length_m / SCALE
    face = nose + 0.005
    builder.add_boundary_block((face, 0.07, 0.0), (face + 0.04, 0.13, depth + 0.03), name="column")
    add_car(builder, "car", rear_x_m=0.05, centre_y_m=0.1, scale=SCALE)
    case = builder.build("car_into_column")
    spec = case.bodies[0]
    case.bodies[0] = replace(spec, initial_state=replace(spec.initial_state, linear_velocity_m_s=np.array([0.3, 0, 0])))
    simulation = Simulation(case, adapter=backend)
    start = simulation.coupling.states[0].position_m.copy()
    reach = nose - start[0]                      # from the centre of mass to the nose
    deepest, highest = -np.inf, 0.0
    while simulation.time_s < 0.1:
        simulation.step()
        centre = simulation.coupling.states[0].position_m
        deepest = max(deepest, centre[0] + reach - face)
        highest = max(highest, abs(centre[2] - start[2]))
    on_car = simulation.state.kind == ParticleKind.BODY_BOUNDARY
    assert deepest > -1e-3                       # it got there
    assert deepest < 1e-3 and simulation.state.position[on_car, 0].max() < face + 1e-3
    assert highest < 1e-3
