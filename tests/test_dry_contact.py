"""Contact without fluid, on every backend: resting, sliding and sticking on
an incline, a head-on collision, a stack."""
import math

import numpy as np
import pytest
import trimesh

from fsi.bodies.backends import available_backends, make_adapter
from fsi.bodies.types import BodyState, RigidBodySpec, Wrench
from fsi.build.geometry import mass_properties
from fsi.bodies.rotation import angle_between

BACKENDS = [pytest.param(name, marks=pytest.mark.skipif(name not in available_backends(), reason=f"{name} not installed"))
            for name in ("builtin", "pybullet")]


def box_body(name, extents, centre, mass=5.0, friction=0.5, restitution=0.0, velocity=(0, 0, 0), tilt_rad=0.0):
    mesh = trimesh.creation.box(extents=extents)
    if tilt_rad:
        mesh.apply_transform(trimesh.transformations.rotation_matrix(tilt_rad, [0, 1, 0]))
    mesh.apply_translation(centre)
    props = mass_properties(mesh, 3, mass_kg=mass)
    return RigidBodySpec(name, props, BodyState(props.centre_of_mass_m, linear_velocity_m_s=velocity),
                         geometry=mesh, friction=friction, restitution=restitution)


def floor(tilt_rad=0.0):
    """A 4 m slab whose top face passes through the origin."""
    mesh = trimesh.creation.box(extents=(4.0, 4.0, 0.2))
    mesh.apply_translation((0, 0, -0.1))
    if tilt_rad:
        mesh.apply_transform(trimesh.transformations.rotation_matrix(tilt_rad, [0, 1, 0]))
    return mesh


def run(adapter, t_end, dt=1e-3, record=None):
    for _ in range(int(round(t_end / dt))):
        for i in range(adapter.body_count):
            adapter.apply_wrench(i, Wrench.zero())
        adapter.step(dt)
        if record is not None:
            record(adapter)


@pytest.mark.parametrize("backend", BACKENDS)
def test_box_dropped_on_the_floor_comes_to_rest_on_it(backend):
    adapter = make_adapter(backend)
    adapter.add_static("floor", floor())
    adapter.add_body(box_body("box", (0.2, 0.2, 0.2), (0.3, -0.2, 0.2)))
    run(adapter, 2.0)
    state = adapter.state(0)
    assert state.position_m[2] - 0.1 > -0.01 * 0.2                       # sunk less than 1 % of its size
    assert np.linalg.norm(state.linear_velocity_m_s) < 1e-3
    assert np.linalg.norm(state.position_m[:2] - (0.3, -0.2)) < 0.01 * 0.2   # no drift
    assert angle_between(state.orientation_wxyz, [1, 0, 0, 0]) < math.radians(0.5)


def incline_travel(backend, theta, mu, t_end):
    adapter = make_adapter(backend)
    adapter.add_static("incline", floor(theta))
    # a 0.1 m cube resting on the slope, 1 m up from the origin
    along = np.array([math.cos(theta), 0.0, -math.sin(theta)])
    normal = np.array([math.sin(theta), 0.0, math.cos(theta)])
    start = -0.5 * along + 0.05 * normal
    adapter.add_body(box_body("block", (0.1, 0.1, 0.1), start, mass=1.0, friction=mu, tilt_rad=theta))
    run(adapter, 0.05)                                                   # settle onto the slope
    s0 = adapter.state(0).position_m @ along
    run(adapter, t_end)
    return adapter.state(0).position_m @ along - s0, adapter.state(0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_block_slides_down_an_incline_with_coulomb_friction(backend):
    theta, mu, t = math.radians(30), 0.3, 0.5
    travel, _ = incline_travel(backend, theta, mu, t)
    expected = 9.81 * (math.sin(theta) - mu * math.cos(theta))
    # the block is moving at the start of the timed stretch: fit s = v0 t + a t^2 / 2 with two runs
    travel_half, _ = incline_travel(backend, theta, mu, t / 2)
    acceleration = 4 * (travel - 2 * travel_half) / t ** 2
    assert acceleration == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize("backend", BACKENDS)
def test_block_sticks_on_an_incline_flatter_than_its_friction_angle(backend):
    travel, state = incline_travel(backend, math.radians(10), 0.3, 1.0)
    assert abs(travel) < 1e-3
    assert np.linalg.norm(state.linear_velocity_m_s) < 1e-3


def restitution_cases():
    for e in (0.0, 0.5, 0.9):
        for dt in (1e-4, 1e-3):
            for backend in BACKENDS:
                yield pytest.param(backend.values[0], e, dt, marks=backend.marks,
                                   id=f"{backend.values[0]}-e{e}-dt{dt:g}")


@pytest.mark.parametrize("backend, restitution, dt", list(restitution_cases()))
def test_head_on_collision_conserves_momentum_and_follows_restitution(backend, restitution, dt):
    """Two bodies combine their restitutions as a product (Bullet's rule, kept by
    both backends), so each gets the square root of the pair's value. The
    rebound must not depend on the fluid's step (1e-4 s in a fine run, 1e-3 s
    in a coarse one)."""
    adapter = make_adapter(backend, gravity_m_s2=(0, 0, 0))
    each = math.sqrt(restitution)
    adapter.add_body(box_body("left", (0.1, 0.1, 0.1), (-0.1, 0, 0), mass=1.0, restitution=each,
                              friction=0.0, velocity=(1.0, 0, 0)))
    adapter.add_body(box_body("right", (0.1, 0.1, 0.1), (0.1, 0, 0), mass=1.0, restitution=each,
                              friction=0.0, velocity=(-1.0, 0, 0)))
    run(adapter, 0.3, dt=dt)
    left, right = adapter.state(0).linear_velocity_m_s, adapter.state(1).linear_velocity_m_s
    assert np.linalg.norm(left + right) < 0.01 * 2.0                     # momentum: 1 % of sum |p|
    separation_speed = right[0] - left[0]
    assert separation_speed == pytest.approx(2.0 * restitution, abs=0.05 * 2.0)


def stack_of_three(backend):
    adapter = make_adapter(backend)
    adapter.add_static("floor", floor())
    for level in range(3):
        adapter.add_body(box_body(f"box{level}", (0.2, 0.2, 0.2), (0.0, 0.0, 0.1 + 0.2 * level), mass=5.0))
    return adapter


@pytest.mark.parametrize("backend", BACKENDS)
def test_stack_of_three_boxes_stays_stacked(backend):
    adapter = stack_of_three(backend)
    run(adapter, 5.0, dt=2e-3)
    for level in range(3):
        state = adapter.state(level)
        np.testing.assert_allclose(state.position_m, (0.0, 0.0, 0.1 + 0.2 * level), atol=0.01 * 0.2)
        assert angle_between(state.orientation_wxyz, [1, 0, 0, 0]) < math.radians(1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_state_round_trips_with_its_quaternion_convention(backend):
    """set_state then state gives back (w, x, y, z), body to world, even for a
    body whose principal axes are not the world's (PyBullet stores the
    principal frame)."""
    from fsi.bodies.types import RigidBodyAdapter
    from fsi.bodies.rotation import from_rotation_vector
    adapter = make_adapter(backend, gravity_m_s2=(0, 0, 0))
    assert isinstance(adapter, RigidBodyAdapter)
    mesh = trimesh.creation.box(extents=(0.4, 0.2, 0.1))
    mesh.apply_transform(trimesh.transformations.rotation_matrix(0.5, [1, 1, 0]))
    props = mass_properties(mesh, 3, mass_kg=2.0)
    assert abs(props.inertia_kg_m2[0, 1]) > 1e-4            # not diagonal in the world frame
    adapter.add_body(RigidBodySpec("tilted", props, BodyState(props.centre_of_mass_m), geometry=mesh))
    q = from_rotation_vector([0.1, -0.3, 0.2])
    target = BodyState([1.0, 2.0, 3.0], q, [0.1, 0.2, 0.3], [0.0, 0.0, 0.5])
    adapter.set_state(0, target)
    state = adapter.state(0)
    np.testing.assert_allclose(state.position_m, target.position_m, atol=1e-9)
    assert angle_between(state.orientation_wxyz, q) < 1e-6
    np.testing.assert_allclose(state.linear_velocity_m_s, target.linear_velocity_m_s, atol=1e-9)
    np.testing.assert_allclose(state.angular_velocity_rad_s, target.angular_velocity_rad_s, atol=1e-9)


def test_builtin_contact_restarts_bit_for_bit_from_its_saved_state():
    """The contact solve starts from the last sub-step's forces (warm start):
    they are part of the saved state, so a restart in the middle of a resting
    stack continues exactly."""
    straight = stack_of_three("builtin")
    run(straight, 0.2, dt=2e-3)
    saved = {key: np.array(value) for key, value in straight.save_state().items()}
    run(straight, 0.1, dt=2e-3)
    restarted = stack_of_three("builtin")
    restarted.load_state(saved)
    run(restarted, 0.1, dt=2e-3)
    for level in range(3):
        np.testing.assert_array_equal(restarted.state(level).position_m, straight.state(level).position_m)
        np.testing.assert_array_equal(restarted.state(level).orientation_wxyz, straight.state(level).orientation_wxyz)


def u_shaped_body(name="u", mass=50.0):
    """A U seen from the side, standing on the floor: two 0.1 x 0.1 x 0.2 m
    walls on a 0.1 m base 0.05 m thick; the slot between them is 0.1 m wide
    and its floor 0.05 m above the ground."""
    parts = []
    for extents, centre in (((0.1, 0.1, 0.2), (-0.1, 0.0, 0.1)), ((0.1, 0.1, 0.2), (0.1, 0.0, 0.1)),
                            ((0.1, 0.1, 0.05), (0.0, 0.0, 0.025))):
        part = trimesh.creation.box(extents=extents)
        part.apply_translation(centre)
        parts.append(part)
    mesh = trimesh.util.concatenate(parts)
    props = mass_properties(mesh, 3, mass_kg=mass)
    return RigidBodySpec(name, props, BodyState(props.centre_of_mass_m), geometry=mesh, friction=0.5)


def u_profile_body(name="u", mass=50.0):
    """The same U as one connected concave mesh: its side profile extruded."""
    from shapely.geometry import Polygon
    profile = Polygon([(-0.15, 0.0), (0.15, 0.0), (0.15, 0.2), (0.05, 0.2), (0.05, 0.05),
                       (-0.05, 0.05), (-0.05, 0.2), (-0.15, 0.2)])
    mesh = trimesh.creation.extrude_polygon(profile, 0.1)          # profile in x-y, extruded along z
    mesh.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0]))
    mesh.apply_translation((0.0, 0.05, 0.0))                        # now x-z profile, y in [-0.05, 0.05]
    props = mass_properties(mesh, 3, mass_kg=mass)
    return RigidBodySpec(name, props, BodyState(props.centre_of_mass_m), geometry=mesh, friction=0.5)


def cube_dropped_into(backend, body):
    adapter = make_adapter(backend)
    adapter.add_static("floor", floor())
    adapter.add_body(body)
    adapter.add_body(box_body("cube", (0.04, 0.04, 0.04), (0.0, 0.0, 0.3), mass=0.5))
    run(adapter, 1.0)
    return adapter, adapter.state(1).position_m[2]


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_body_built_of_convex_pieces_collides_as_those_pieces(backend):
    """With its convex hull the U would be a solid block and a cube dropped
    into its slot would rest on top (centre at 0.22 m); as its three boxes,
    the cube falls into the slot and rests on its floor (centre at 0.07 m)."""
    adapter, cube_z = cube_dropped_into(backend, u_shaped_body())
    assert adapter.collision_shapes["u"] == "3 convex parts (its connected components)"
    assert adapter.collision_shapes["cube"] == "convex hull"
    assert cube_z == pytest.approx(0.07, abs=0.005)


@pytest.mark.skipif("pybullet" not in available_backends(), reason="pybullet not installed")
def test_pybullet_collides_a_concave_piece_as_its_convex_decomposition_and_says_so():
    from fsi.adapters.pybullet import ConvexDecompositionNotice
    with pytest.warns(ConvexDecompositionNotice, match="convex decomposition"):
        adapter, cube_z = cube_dropped_into("pybullet", u_profile_body())
    assert adapter.collision_shapes["u"].startswith("convex decomposition (V-HACD")
    assert cube_z == pytest.approx(0.07, abs=0.01)


def test_builtin_says_it_fills_the_hollow_of_a_concave_piece():
    """No decomposition in the built-in backend (it would need coacd or
    vhacdx): a concave piece collides as its hull, and the backend says so."""
    adapter, cube_z = cube_dropped_into("builtin", u_profile_body())
    assert adapter.collision_shapes["u"].startswith("convex hull of a concave mesh")
    assert cube_z == pytest.approx(0.22, abs=0.005)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_state_read_follows_every_change_of_the_body(backend):
    """What a backend's state() gives follows a set_state and a step, and
    reading it changes nothing (fsi.bodies.coupling reads it once a step)."""
    adapter = make_adapter(backend, gravity_m_s2=(0, 0, 0))
    adapter.add_body(box_body("box", (0.2, 0.2, 0.2), (0.0, 0.0, 1.0), mass=2.0))
    first = adapter.state(0)
    assert adapter.state(0).position_m.tolist() == first.position_m.tolist()
    adapter.set_state(0, BodyState([1.0, 0.0, 1.0], linear_velocity_m_s=[0.5, 0.0, 0.0]))
    moved = adapter.state(0)
    np.testing.assert_allclose(moved.position_m, [1.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(moved.linear_velocity_m_s, [0.5, 0.0, 0.0], atol=1e-12)
    adapter.apply_wrench(0, Wrench(np.array([4.0, 0.0, 0.0]), np.zeros(3)))
    adapter.step(0.01)
    stepped = adapter.state(0)
    # 0.01 s at 0.5 m/s plus the push of F / m = 2 m/s^2
    assert stepped.position_m[0] > 1.0 + 0.5 * 0.01
    assert stepped.linear_velocity_m_s[0] == pytest.approx(0.5 + 2.0 * 0.01, rel=1e-6)
