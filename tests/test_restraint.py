"""A body on a rig (fsi.bodies.restraint.BodyRig): springs, dampers and mass
carried along one axis act as the linear oscillator they are, on both
backends, and a rig that cannot be modelled is refused."""
import math

import numpy as np
import pytest

from fsi.bodies.restraint import BodyRig, carried_mass_scale, rig_force
from fsi.bodies.types import BodyState, MassProperties, RigidBodySpec
from fsi.build.case import CaseBuilder
from fsi.build.geometry import box_prism
from fsi.config import ConfigError, SPHParameters
from fsi.system import Simulation

DP = 0.02
BOX_MASS = 0.1 * 0.1 * 800.0      # kg per metre


def box_on_a_spring(adapter: str, rig: BodyRig) -> Simulation:
    """A box in the air, high in a tank (its water far below), pushed along x."""
    parameters = SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=20.0)
    builder = CaseBuilder(parameters).add_fluid_block((0, 0, 0), (1.0, 0, 0.04))
    builder.add_tank((0, 0, 0), (1.0, 0, 2.0))
    builder.add_body("box", box_prism(0.1, 0.1, (0.5, 0.0, 1.5)), density_kg_m3=800.0,
                     velocity_m_s=(0.2, 0.0, 0.0), rig=rig)
    return Simulation(builder.build("box on a spring"), adapter=adapter)


def sway_record(simulation: Simulation, duration_s: float):
    start = simulation.coupling.states[0].position_m[0]
    times, sway = [], []
    while simulation.time_s < duration_s:
        simulation.step()
        times.append(simulation.time_s)
        sway.append(simulation.coupling.states[0].position_m[0] - start)
    return np.array(times), np.array(sway)


@pytest.mark.parametrize("adapter", ["builtin", "pybullet"])
def test_a_spring_with_carried_mass_and_a_damper_oscillates_as_a_linear_oscillator(adapter):
    """k = 8000 N/m, m = 8 kg, carried 8 kg: omega = sqrt(k / 16) = 22.4 rad/s; damping
    c = 16 N s/m: the amplitude decays as exp(-c t / (2 (m + m_r))) = exp(-0.5 t)."""
    stiffness, carried, damping = 8000.0, BOX_MASS, 16.0
    simulation = box_on_a_spring(adapter, BodyRig((stiffness, 0, 0), (damping, 0, 0), (carried, 0, 0)))
    t, x = sway_record(simulation, 0.45)    # before it falls to the water
    total = BOX_MASS + carried
    omega = math.sqrt(stiffness / total - (damping / (2 * total)) ** 2)
    expected = 0.2 / omega * np.exp(-damping / (2 * total) * t) * np.sin(omega * t)
    assert np.max(np.abs(x - expected)) < 0.02 * 0.2 / omega
    # without the carried mass the same spring is sqrt(2) faster: the scaling acts
    free = box_on_a_spring(adapter, BodyRig((stiffness, 0, 0)))
    t_free, x_free = sway_record(free, 0.2)
    crossing = t_free[np.flatnonzero((x_free[:-1] > 0) & (x_free[1:] <= 0))[0]]
    assert crossing == pytest.approx(math.pi / math.sqrt(stiffness / BOX_MASS), rel=0.02)
    rig_x = free.coupling.last_rig_forces[0, 0]
    assert rig_x == pytest.approx(-stiffness * x_free[-2], rel=0.05, abs=1.0)


def test_rig_force_and_scale():
    rig = BodyRig((10.0, 0, 0), (2.0, 0, 3.0), (1.0, 0, 0))
    force = rig_force(rig, np.array([1.5, 0, 2]), np.array([0.5, 7.0, -1.0]), np.array([1.0, 0, 2]))
    np.testing.assert_allclose(force, [-10 * 0.5 - 2 * 0.5, 0.0, 3.0])
    np.testing.assert_allclose(carried_mass_scale(rig, 3.0), [0.75, 1.0, 1.0])


@pytest.mark.parametrize("values, message", [
    ({"stiffness_n_m": (-1.0, 0, 0)}, "stiffness_n_m must be three finite numbers >= 0"),
    ({"damping_n_s_m": (0, math.nan, 0)}, "damping_n_s_m must be three"),
    ({"carried_mass_kg": (1.0, 2.0)}, "carried_mass_kg must be three")])
def test_a_bad_rig_is_refused(values, message):
    with pytest.raises(ConfigError, match=message):
        BodyRig(**values)


def test_mass_carried_along_gravity_is_refused():
    builder = CaseBuilder(SPHParameters(dim=2, particle_spacing_m=DP, sound_speed_m_s=20.0))
    with pytest.raises(ConfigError, match="carries mass along z, which has gravity on it"):
        builder.add_body("box", box_prism(0.1, 0.1, (0.5, 0.0, 1.5)), density_kg_m3=800.0,
                         rig=BodyRig(carried_mass_kg=(0, 0, 1.0)))


def test_a_rig_must_be_a_body_rig():
    mass = MassProperties(1.0, np.zeros(3), np.eye(3))
    with pytest.raises(ConfigError, match="rig must be a fsi.bodies.restraint.BodyRig"):
        RigidBodySpec("box", mass, BodyState(np.zeros(3)), rig={"stiffness": 1.0})
