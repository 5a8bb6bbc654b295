"""The built-in rigid-body integrator: Euler's equations, conservation, order
of accuracy, locked degrees of freedom."""
import math

import numpy as np
import pytest

from fsi.adapters.builtin import BuiltinAdapter
from fsi.bodies.types import (BodyState, DegreesOfFreedom, MassProperties, RigidBodyAdapter, RigidBodySpec, Wrench)
from fsi.config import ConfigError
from fsi.bodies.rotation import angle_between, to_matrix

BOX_MOMENTS = np.diag([1.0, 2.0, 3.0])      # kg m^2: distinct, so axis 1 is the intermediate one


def spec(inertia=BOX_MOMENTS, omega=(0, 0, 0), velocity=(0, 0, 0), dofs=DegreesOfFreedom(), mass=2.0):
    return RigidBodySpec("b", MassProperties(mass, np.zeros(3), inertia),
                         BodyState(np.zeros(3), linear_velocity_m_s=velocity, angular_velocity_rad_s=omega), dofs)


def free_spin(omega, t_end, dt, inertia=BOX_MOMENTS, record=None):
    adapter = BuiltinAdapter(gravity_m_s2=(0, 0, 0))
    adapter.add_body(spec(inertia, omega))
    for step in range(int(round(t_end / dt))):
        adapter.apply_wrench(0, Wrench.zero())
        adapter.step(dt)
        if record is not None:
            record.append(adapter.state(0))
    return adapter.state(0)


def momentum_and_energy(state, inertia=BOX_MOMENTS):
    rotation = to_matrix(state.orientation_wxyz)
    world = rotation @ inertia @ rotation.T
    omega = state.angular_velocity_rad_s
    return world @ omega, 0.5 * omega @ world @ omega


def test_builtin_adapter_meets_the_protocol():
    assert isinstance(BuiltinAdapter(), RigidBodyAdapter)


def test_torque_free_rotation_conserves_angular_momentum_and_energy_over_many_periods():
    omega0 = np.array([0.3, 0.1, 2.0])      # near the stable major axis
    L0, E0 = momentum_and_energy(BodyState(np.zeros(3), angular_velocity_rad_s=omega0))
    history = []
    free_spin(omega0, t_end=200.0, dt=0.01, record=history)   # about 60 spin periods
    worst_L = max(np.linalg.norm(momentum_and_energy(s)[0] - L0) for s in history) / np.linalg.norm(L0)
    worst_E = max(abs(momentum_and_energy(s)[1] - E0) for s in history) / E0
    worst_norm = max(abs(np.linalg.norm(s.orientation_wxyz) - 1.0) for s in history)
    assert worst_L < 1e-10          # the splitting keeps L exactly
    assert worst_E < 1e-3           # and the energy within a bounded error (no drift)
    assert worst_norm < 1e-12


def test_intermediate_axis_spin_flips():
    """Dzhanibekov effect: a spin about the intermediate axis (here body y) is
    unstable, and the body turns over and back periodically."""
    history = []
    free_spin([1e-3, 2.0, 1e-3], t_end=40.0, dt=0.005, record=history)
    body_y_in_world_y = np.array([to_matrix(s.orientation_wxyz)[1, 1] for s in history])
    assert body_y_in_world_y.min() < -0.99        # turned over
    flips = np.count_nonzero(np.diff(np.sign(body_y_in_world_y)) != 0)
    assert flips >= 2                               # and back again


def test_rotation_is_second_order_in_time():
    omega0 = [0.7, 1.3, -0.4]
    reference = free_spin(omega0, 4.0, 1e-4).orientation_wxyz
    errors = [angle_between(free_spin(omega0, 4.0, dt).orientation_wxyz, reference) for dt in (0.02, 0.01)]
    assert 3.5 < errors[0] / errors[1] < 4.5


def test_translation_under_a_position_dependent_force_is_second_order():
    """A spring F = -k x through the wrench: the fluid-coupling pattern
    (state -> wrench -> step) must keep second order."""
    k, mass, t_end = 8.0, 2.0, 3.0

    def run(dt):
        adapter = BuiltinAdapter(gravity_m_s2=(0, 0, 0))
        adapter.add_body(spec(velocity=(0.0, 0.0, 1.0), mass=mass))
        for _ in range(int(round(t_end / dt))):
            x = adapter.state(0).position_m
            adapter.apply_wrench(0, Wrench(-k * x, np.zeros(3)))
            adapter.step(dt)
        return adapter.state(0).position_m[2]

    omega = math.sqrt(k / mass)
    exact = math.sin(omega * t_end) / omega
    errors = [abs(run(dt) - exact) for dt in (0.01, 0.005)]
    assert 3.5 < errors[0] / errors[1] < 4.5


def test_free_fall_is_exact_under_gravity():
    adapter = BuiltinAdapter(gravity_m_s2=(0, 0, -9.81))
    adapter.add_body(spec(velocity=(1.0, 0.0, 2.0)))
    for dt in [0.01, 0.02, 0.005, 0.013]:
        adapter.apply_wrench(0, Wrench.zero())
        adapter.step(dt)
    t = 0.048
    state = adapter.state(0)
    np.testing.assert_allclose(state.position_m, [t, 0.0, 2.0 * t - 0.5 * 9.81 * t * t], atol=1e-12)
    np.testing.assert_allclose(state.linear_velocity_m_s, [1.0, 0.0, 2.0 - 9.81 * t], atol=1e-12)


def test_planar_body_stays_in_the_plane_and_turns_about_y_only():
    adapter = BuiltinAdapter()
    inertia = np.array([[1.0, 0.2, 0.1], [0.2, 2.0, 0.3], [0.1, 0.3, 3.0]])   # products of inertia too
    adapter.add_body(spec(inertia, omega=(0.5, 1.0, 0.5), velocity=(1.0, 1.0, 0.0),
                          dofs=DegreesOfFreedom.planar_xz()))
    for _ in range(500):
        adapter.apply_wrench(0, Wrench([1.0, 5.0, 0.0], [3.0, 0.5, -2.0]))
        adapter.step(0.01)
    state = adapter.state(0)
    assert state.position_m[1] == 0.0 and state.linear_velocity_m_s[1] == 0.0
    q = state.orientation_wxyz
    assert q[1] == pytest.approx(0.0, abs=1e-14) and q[3] == pytest.approx(0.0, abs=1e-14)
    # about y alone: I_yy omega_y' = torque_y
    assert state.angular_velocity_rad_s[1] == pytest.approx(1.0 + 0.5 * 5.0 / 2.0, rel=1e-12)


def test_heave_only_body_moves_vertically_only():
    adapter = BuiltinAdapter()
    adapter.add_body(spec(dofs=DegreesOfFreedom.heave_only()))
    for _ in range(100):
        adapter.apply_wrench(0, Wrench([3.0, -2.0, 30.0], [1.0, 1.0, 1.0]))
        adapter.step(0.01)
    state = adapter.state(0)
    assert state.position_m[0] == 0.0 and state.position_m[1] == 0.0
    assert state.position_m[2] == pytest.approx(0.5 * (30.0 / 2.0 - 9.81) * 1.0, rel=1e-12)
    assert angle_between(state.orientation_wxyz, [1, 0, 0, 0]) == 0.0


def test_bad_inputs_are_named():
    with pytest.raises(ConfigError, match="mass must be positive"):
        MassProperties(-1.0, np.zeros(3), np.eye(3))
    with pytest.raises(ConfigError, match="positive definite"):
        MassProperties(1.0, np.zeros(3), np.diag([1.0, 0.0, 1.0]))
    with pytest.raises(ConfigError, match="exactly two"):
        DegreesOfFreedom(rotation=(True, True, False))
    with pytest.raises(ConfigError, match="centre of mass"):
        RigidBodySpec("b", MassProperties(1.0, np.zeros(3), np.eye(3)), BodyState([1.0, 0, 0]))
    with pytest.raises(ConfigError, match="no body with index 3"):
        BuiltinAdapter().state(3)
