"""Laminar viscosity (Lo & Shao 2002): the pair term as written, and equal and opposite."""
import numpy as np

from fsi.config import SPHParameters
from fsi.sph.kernels import KERNEL_IDS, gradient_factor, normalisation
from fsi.sph.neighbors import CellList
from fsi.sph.particles import SINGLE_ROUNDOFF, ParticleKind, ParticleState
from fsi.sph.rates import FluidRates


def pair_accelerations(nu):
    p = SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=10.0, gravity_m_s2=(0, 0, 0),
                      artificial_viscosity_alpha=0.0, xsph_epsilon=0.0, laminar_viscosity_m2_s=nu)
    position = np.array([[0.0, 0, 0.0], [0.008, 0, 0.006]])
    velocity = np.array([[0.3, 0, 0.0], [0.0, 0, -0.1]])
    state = ParticleState.from_arrays(position, velocity, 1000.0, [0.1, 0.2], ParticleKind.FLUID)
    cells = CellList.build(state.position, p.support_radius_m, state.kind)
    return FluidRates(p)(state, cells).acceleration.copy(), p, state


def test_laminar_term_is_lo_and_shao_and_conserves_momentum():
    nu = 1e-3
    with_viscosity, p, state = pair_accelerations(nu)
    without, _, _ = pair_accelerations(0.0)
    viscous = with_viscosity - without
    r = state.position[0] - state.position[1]
    v = state.velocity[0] - state.velocity[1]
    h = p.smoothing_length_m
    distance = np.linalg.norm(r)
    grad = gradient_factor(distance, h, normalisation(p.kernel, 2, h), KERNEL_IDS[p.kernel]) * r
    expected = state.mass[1] * 4 * nu * (r @ grad) / ((1000.0 + 1000.0) * (distance ** 2 + 0.01 * h * h)) * v
    # accelerations are stored in single precision, each rounded once
    np.testing.assert_allclose(viscous[0], expected, rtol=4 * SINGLE_ROUNDOFF)
    force = np.abs(state.mass[0] * viscous[0])
    np.testing.assert_allclose(state.mass[0] * viscous[0] + state.mass[1] * viscous[1], 0.0,
                               atol=4 * SINGLE_ROUNDOFF * force.max())
    assert viscous[0] @ v < 0          # it brakes the relative motion
