"""Fluid-body coupling (seed Eqs. 12-15): wrenches, rigid kinematics without
drift, buoyancy, momentum exchange, plane-keeping in 2D."""
import numpy as np
import pytest

from fsi.bodies.types import DegreesOfFreedom
from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.bodies.coupling import fluid_wrenches
from fsi.build.geometry import box_mesh, box_prism, cylinder_prism
from fsi.bodies.motion import SteadyRotation
from fsi.sph.particles import ParticleKind, ParticleState
from fsi.bodies.rotation import from_rotation_vector, to_matrix
from fsi.system import Simulation

LOCKED = DegreesOfFreedom((False,) * 3, (False,) * 3)


def test_wrench_is_the_sum_of_particle_forces_and_their_moments():
    position = [[1.0, 0, 0], [0, 0, 1.0], [5.0, 0, 0]]
    kind = [ParticleKind.BODY_BOUNDARY, ParticleKind.BODY_BOUNDARY, ParticleKind.FLUID]
    state = ParticleState.from_arrays(position, np.zeros((3, 3)), 1000.0, 2.0, kind, group=[0, 0, -1])
    acceleration = np.array([[0.0, 0.0, 3.0], [1.0, 0.0, 0.0], [9.0, 9.0, 9.0]])
    forces, torques = fluid_wrenches(state, acceleration, np.array([[0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(forces[0], [2.0, 0.0, 6.0])
    # (1,0,0) x (0,0,6) + (0,0,1) x (2,0,0) = (0,-6,0) + (0,2,0)
    np.testing.assert_allclose(torques[0], [0.0, -4.0, 0.0])


def small_tank(dp=0.01, gravity=-9.81, **scheme):
    parameters = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0,
                               gravity_m_s2=(0.0, 0.0, gravity), **scheme)
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0, 0, 0), (0.4, 0, 0.4))
    builder.add_tank((0, 0, 0), (0.4, 0, 0.5))
    return builder


def test_prescribed_rotation_moves_particles_rigidly_and_exactly():
    builder = small_tank()
    pivot = (0.2, 0.0, 0.25)
    omega = (0.0, 2.0, 0.0)
    group = builder.add_structure(box_prism(0.06, 0.02, pivot), motion=SteadyRotation(pivot, omega))
    simulation = Simulation(builder.build("paddle"))
    for _ in range(200):
        simulation.step()
    s = simulation.state
    paddle = (s.kind == ParticleKind.MOVING_BOUNDARY) & (s.group == group)
    rotation = to_matrix(from_rotation_vector(np.asarray(omega) * simulation.time_s))
    arm = (s.reference_position[paddle] - pivot) @ rotation.T
    np.testing.assert_allclose(s.position[paddle], pivot + arm, atol=1e-12)
    np.testing.assert_allclose(s.velocity[paddle], np.cross(omega, arm), atol=1e-12)


def test_placing_a_turned_body_turns_its_ghost_offsets_with_it():
    """mDBC ghost offsets are wall-normal vectors fixed in the body: a turn of
    the body since its last placement turns them by the same rotation."""
    from fsi.bodies.types import BodyState
    from fsi.bodies.coupling import place_rigid_group
    position = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    state = ParticleState.from_arrays(position, np.zeros((2, 3)), 1000.0, 1.0, ParticleKind.BODY_BOUNDARY,
                                      group=0, reference_positions=True, ghost_offset=[[0.1, 0, 0], [0, 0, -0.2]])
    q = from_rotation_vector([0.0, 0.5 * np.pi, 0.0])            # x -> -z, z -> x
    body = BodyState([0.0, 0.0, 0.0], q, [0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    place_rigid_group(state, np.arange(2), np.zeros(3), body, to_matrix(q))
    np.testing.assert_allclose(state.position, [[0, 0, -1.0], [1.0, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(state.velocity, [[-1.0, 0, 0], [0, 0, -1.0]], atol=1e-7)     # omega x arm
    np.testing.assert_allclose(state.ghost_offset, [[0, 0, -0.1], [-0.2, 0, 0]], atol=1e-15)


def _lift_on_held_box(width, height, centre, until_s=0.4, after_s=0.1):
    """The fluid's vertical force [N/m] on a box held still in the small tank,
    averaged over after_s < t < until_s."""
    builder = small_tank()
    builder.add_body("held", box_prism(width, height, (centre[0], 0.0, centre[1])), density_kg_m3=2000.0,
                     dofs=LOCKED)
    simulation = Simulation(builder.build("held"))
    lift = []
    while simulation.time_s < until_s:
        simulation.step()
        if simulation.time_s > after_s:
            lift.append(simulation.coupling.last_forces[0, 2])
    return float(np.mean(lift))


@pytest.mark.parametrize("side, centre", [(0.1, (0.2, 0.2)),        # faces on the fluid lattice's cell faces
                                          (0.1, (0.205, 0.205)),    # dp/2 off them in x and z
                                          (0.105, (0.2, 0.2))])     # sides of 10.5 dp
def test_submerged_fixed_body_feels_buoyancy_rho_g_v(side, centre):
    """Wherever the body lies on the fluid's lattice. With the fluid's first
    layers left on the lattice (not fitted to the outline) the two boxes off
    it felt 1.18 and 1.25 rho g V: the gap between them and the fluid held."""
    assert _lift_on_held_box(side, side, centre) == pytest.approx(1000.0 * 9.81 * side * side, rel=0.03)


@pytest.mark.parametrize("size, centre", [((0.1, 0.1, 0.06), (0.155, 0.155, 0.15)),     # dp/4 off the lattice
                                          ((0.11, 0.09, 0.07), (0.15, 0.15, 0.15))],    # 5.5 x 4.5 x 3.5 dp
                         ids=["box_off_lattice", "box_of_half_dp_sides"])
def test_submerged_fixed_3d_body_feels_buoyancy_rho_g_v(size, centre):
    """3D, at 3-5.5 dp a side. With the fluid's lattice cut at 0.45 dp
    around them (its first layer up to 1.45 dp off) they felt 1.18 and 1.37
    rho g V; on the lattice 1.00."""
    dp = 0.02
    parameters = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=20.0)
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0, 0, 0), (0.3, 0.3, 0.3))
    builder.add_tank((0, 0, 0), (0.3, 0.3, 0.3 + 3 * dp))
    builder.add_body("held", box_mesh(size, centre), density_kg_m3=2000.0, dofs=LOCKED)
    simulation = Simulation(builder.build("held3d"))
    lift = []
    while simulation.time_s < 0.2:          # measured 0.993 and 1.005 (0.995 and 1.006 to 0.3 s)
        simulation.step()
        if simulation.time_s > 0.1:
            lift.append(simulation.coupling.last_forces[0, 2])
    assert np.mean(lift) == pytest.approx(1000.0 * 9.81 * np.prod(size), rel=0.03)


def test_a_submerged_cylinder_released_from_rest_accelerates_as_potential_flow_says():
    """The water's reaction (seed Eq. 13) is the body's added mass: a 2D
    cylinder of 500 kg/m^3 released at rest in the middle of the small tank
    accelerates at g (rho_w - rho_b) / (rho_b + Ca rho_w) = 3.27 m/s^2 with
    an unbounded cylinder's Ca = 1; without the reaction it would be 9.81.
    The walls and the free surface, two diameters from it, change Ca by a few
    per cent. Measured over the first 0.1 s (15.8 mm): 3.08 m/s^2 with the
    laminar viscosity; with Monaghan's alpha = 0.1, whose viscosity
    alpha h c0 / 8 is 3,500 times water's at this dp, 2.26."""
    builder = small_tank(artificial_viscosity_alpha=0.0, laminar_viscosity_m2_s=1e-6, density_diffusion="fourtakas")
    builder.add_body("cylinder", cylinder_prism(0.08, (0.2, 0.0, 0.2)), density_kg_m3=500.0,
                     dofs=DegreesOfFreedom((False, False, True), (False,) * 3))
    simulation = Simulation(builder.build("released"))
    while simulation.time_s < 0.1:
        simulation.step()
    body = simulation.coupling.states[0]
    mean_acceleration = body.linear_velocity_m_s[2] / simulation.time_s
    assert mean_acceleration == pytest.approx(9.81 * 500.0 / (500.0 + 1000.0), rel=0.10)
    assert body.position_m[2] - 0.2 == pytest.approx(0.5 * mean_acceleration * simulation.time_s ** 2, rel=0.05)


@pytest.mark.parametrize("bottom", [0.3475, 0.3525])     # a quarter spacing below and above a lattice line
def test_body_held_through_the_surface_feels_the_water_it_displaces(bottom):
    """A box held at a draft, as a floating one rides, feels rho g B draft.
    Its bottom misses the fluid lattice's lines, so the fitted layers under it
    hold a quarter layer too many or too few; with every fluid particle at
    rho0 dp^2 it felt 0.961 and 1.045 of that (fsi.build.fluid_fitting.water_shares_2d)."""
    width, height, level = 0.1, 0.1, 0.4
    lift = _lift_on_held_box(width, height, (0.2, bottom + 0.5 * height))
    assert lift == pytest.approx(1000.0 * 9.81 * width * (level - bottom), rel=0.02)


@pytest.mark.parametrize("integrator", ["verlet", "symplectic"])
def test_fluid_and_free_body_conserve_linear_momentum_without_gravity(integrator):
    """No walls, no gravity: a slab of water thrown at a free body. Every pair
    force acts equally on both, so the total momentum stays what it was."""
    parameters = SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=20.0, gravity_m_s2=(0, 0, 0),
                               integrator=integrator, verlet_euler_every_steps=0, shepard_every_steps=0)
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0.0, 0, 0.0), (0.1, 0, 0.2))
    builder.add_body("block", box_prism(0.05, 0.1, (0.2, 0.0, 0.1)), density_kg_m3=600.0)
    case = builder.build("throw", hydrostatic=False)
    case.state.velocity[case.state.fluid, 0] = 1.0
    case.state.velocity_previous[:] = case.state.velocity
    simulation = Simulation(case)
    mass = case.bodies[0].mass.mass_kg

    def momentum():
        s = simulation.state
        fluid = s.mass[s.fluid, None].astype(float) * s.velocity[s.fluid]
        return fluid.sum(axis=0) + mass * simulation.coupling.states[0].linear_velocity_m_s

    start = momentum()
    while simulation.time_s < 0.1:
        simulation.step()
    body_velocity = simulation.coupling.states[0].linear_velocity_m_s
    assert body_velocity[0] > 0.05                      # the water did push the body
    np.testing.assert_allclose(momentum(), start, atol=0.01 * abs(start[0]))


def test_free_body_in_a_2d_run_stays_in_the_plane():
    builder = small_tank()
    builder.add_body("free", box_prism(0.08, 0.04, (0.15, 0.0, 0.39)), density_kg_m3=500.0,
                     velocity_m_s=(0.3, 0.5, 0.0), angular_velocity_rad_s=(1.0, 2.0, 3.0))
    simulation = Simulation(builder.build("plane"))
    assert simulation.case.bodies[0].dofs == DegreesOfFreedom.planar_xz()
    for _ in range(300):
        simulation.step()
    s = simulation.state
    body = s.kind == ParticleKind.BODY_BOUNDARY
    assert np.all(s.position[body, 1] == 0.0) and np.all(s.velocity[body, 1] == 0.0)
    state = simulation.coupling.states[0]
    assert state.angular_velocity_rad_s[[0, 2]].tolist() == [0.0, 0.0]
    assert abs(state.angular_velocity_rad_s[1]) > 0         # it does turn, about y


def test_heavy_body_dropped_on_the_floor_does_not_pass_through_it():
    """DBC contact: body particles feel wall particles as fluid does, so the
    floor holds a brick dropped on it (the DBC contact is springy: it bounces)."""
    dp = 0.01
    parameters = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0)
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0.0, 0, 0), (0.1, 0, 0.05))            # water off to one side
    builder.add_tank((0, 0, 0), (0.5, 0, 0.3))
    builder.add_body("brick", box_prism(0.1, 0.05, (0.35, 0.0, 0.1)), density_kg_m3=2500.0)
    simulation = Simulation(builder.build("drop"))
    lowest, largest_contact = np.inf, 0.0
    while simulation.time_s < 0.2:
        simulation.step()
        lowest = min(lowest, simulation.coupling.states[0].position_m[2] - 0.025)
        largest_contact = max(largest_contact, simulation.coupling.last_contact_forces[0, 2])
    assert lowest > -0.5 * dp                                # the wall's surface is at z = 0
    assert simulation.coupling.states[0].linear_velocity_m_s[2] > 0      # bounced back up
    assert largest_contact > 10 * 2500.0 * 9.81 * 0.005     # an impact, many times the weight
    assert np.all(simulation.coupling.last_forces == 0.0)     # no water touched it
