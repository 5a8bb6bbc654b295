"""Prescribed-motion DBC walls follow their law exactly and push the fluid."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.bodies.motion import ConstantVelocityAfter, TabulatedTranslation
from fsi.sph.particles import ParticleKind
from fsi.system import Simulation


def piston_case(motion):
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0, gravity_m_s2=(0, 0, -9.81))
    builder = CaseBuilder(p)
    builder.add_fluid_block((0, 0, 0), (0.8, 0, 0.2))
    builder.add_tank((-0.1, 0, 0), (1.0, 0, 0.4))
    group = builder.add_boundary_block((-0.1, 0, 0), (0.0, 0, 0.4), motion=motion)
    return builder.build("piston"), group


def test_piston_follows_its_law_and_pushes_the_water():
    law = ConstantVelocityAfter(velocity_m_s=(0.3, 0.0, 0.0), start_s=0.01)
    case, group = piston_case(law)
    simulation = Simulation(case)
    while simulation.time_s < 0.15:
        simulation.step()
    s = simulation.state
    piston = (s.kind == ParticleKind.MOVING_BOUNDARY) & (s.group == group)
    assert piston.sum() == 5 * 20
    np.testing.assert_allclose(s.position[piston] - s.reference_position[piston],
                               np.broadcast_to(law.state(simulation.time_s).position_m, (piston.sum(), 3)), atol=1e-12)
    np.testing.assert_allclose(s.velocity[piston], np.broadcast_to([0.3, 0, 0], (piston.sum(), 3)))
    # the water next to the piston moves with it
    near = s.fluid & (s.position[:, 0] < 0.1)
    assert s.velocity[near, 0].mean() > 0.1


def test_tabulated_motion_gives_its_derivative():
    law = TabulatedTranslation(lambda t: np.array([0.05 * np.sin(3.0 * t), 0.0, 0.0]))
    for t in (0.0, 0.3, 1.1):
        assert law.state(t).linear_velocity_m_s[0] == pytest.approx(0.15 * np.cos(3.0 * t), rel=1e-6)
