"""One particle's rates over all its neighbours: the GPU path's pair loop
(fsi.sph.gpu.kernels runs it one thread per particle), the same terms of
fsi.sph.terms as the CPU's fused loop (fsi.sph.pair_kernel), which takes
each pair once and adds it into both rows. A GPU thread writes its own row
only, so each pair is evaluated from both sides and no two threads write
the same memory. Plain Numba functions: the CPU compiles them too, so that
this loop is tested against the CPU's without a GPU (fsi.sph.gpu.reference).

Only what the GPU path runs: fluid and fixed walls (DBC), with the tensile
correction, artificial and laminar viscosity, XSPH and density diffusion."""
from __future__ import annotations

import math

from numba import njit

from fsi.sph.kernels import kernel_and_gradient
from fsi.sph.neighbors import row_count, row_offsets, row_range
from fsi.sph.pair_kernel import pair_coefficient, particle_scalars
from fsi.sph.particles import ParticleKind
from fsi.sph.terms import diffusion
from fsi.sph.terms.continuity import continuity_contribution
from fsi.sph.terms.eos import tait_pressure
from fsi.sph.terms.laminar import laminar_factor
from fsi.sph.terms.viscosity import mu
from fsi.sph.terms.xsph import xsph_weight

FLUID = int(ParticleKind.FLUID)


@njit(cache=True, inline="always")
def store_particle_rates(a, particles, grid, constants, laminar_nu, diffusion_id, rates):
    """Particle a's finished rates into its rows of `rates` (the groups of
    fsi.sph.groups; laminar_nu and diffusion_id None where off): Eq. 5's
    acceleration with gravity for fluid, Eq. 7's density rate with
    diffusion, Eq. 9's XSPH velocity times epsilon, and the signal speed
    c_a + max_b |mu_ab| (0 for a wall particle without fluid within its
    support, which has no part in the time step)."""
    position, velocity, density, mass, kind = (particles.position, particles.velocity, particles.density,
                                               particles.mass, particles.kind)
    cell_start, order, cell_of, shape, reach = grid.cell_start, grid.order, grid.cell_of, grid.shape, grid.reach
    h, alpha_d, kernel_id, eta2 = constants.h, constants.alpha_d, constants.kernel_id, constants.eta2
    rho0, tait_b, gamma, c0 = constants.rho0, constants.tait_b, constants.gamma, constants.c0
    tensile_inverse_w_dp = constants.tensile_inverse_w_dp
    gravity = constants.gravity
    support2 = constants.support * constants.support
    inverse_h = 1.0 / h
    fluid_a = kind[a] == FLUID
    xa, ya, za, vxa, vya, vza, rho_a, p_a, c_a, tensile_a = particle_scalars(
        a, position, velocity, density, rho0, tait_b, gamma, c0, tensile_inverse_w_dp > 0.0)
    ax = 0.0
    ay = 0.0
    az = 0.0
    drho = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    mu_max = 0.0
    interacting = fluid_a
    for row in range(row_count(shape, reach)):
        dy, dz = row_offsets(row, shape, reach)
        start, end = row_range(cell_start, shape, cell_of[a], dy, dz, reach)
        for k in range(start, end):
            b = order[k]
            fluid_b = kind[b] == FLUID
            if b == a or not (fluid_a or fluid_b):
                continue                                  # boundary pairs do not interact
            rx = xa - position[b, 0]
            ry = ya - position[b, 1]
            rz = za - position[b, 2]
            r2 = rx * rx + ry * ry + rz * rz
            if r2 >= support2 or r2 < 1e-24:
                continue
            interacting = True
            r = math.sqrt(r2)
            w_ab, factor = kernel_and_gradient(r, inverse_h, alpha_d, kernel_id)
            gx = factor * rx
            gy = factor * ry
            gz = factor * rz
            vx = vxa - velocity[b, 0]
            vy = vya - velocity[b, 1]
            vz = vza - velocity[b, 2]
            m_b = float(mass[b])
            rho_b = float(density[b])
            mu_ab = mu(vx * rx + vy * ry + vz * rz, r2, h, eta2)
            mu_max = max(mu_max, abs(mu_ab))
            coefficient = pair_coefficient(mu_ab, p_a, rho_a, c_a, tensile_a,
                                           tait_pressure(rho_b, rho0, tait_b, gamma), rho_b, w_ab,
                                           constants.alpha_visc if fluid_a and fluid_b else constants.alpha_visc_wall,
                                           tensile_inverse_w_dp, rho0, c0, gamma)
            ax -= m_b * coefficient * gx                  # Eq. 5
            ay -= m_b * coefficient * gy
            az -= m_b * coefficient * gz
            drho += continuity_contribution(m_b, vx * gx + vy * gy + vz * gz)      # Eq. 7
            if laminar_nu is not None:
                lam = laminar_factor(laminar_nu, rx * gx + ry * gy + rz * gz, rho_a, rho_b, r2, eta2)
                ax += m_b * lam * vx
                ay += m_b * lam * vy
                az += m_b * lam * vz
            if fluid_a and fluid_b:
                weight = xsph_weight(1.0, rho_a, rho_b, w_ab)                      # Eq. 9
                sx -= m_b * weight * vx
                sy -= m_b * weight * vy
                sz -= m_b * weight * vz
                if diffusion_id is not None:
                    psi, _ = diffusion.density_differences(diffusion_id, rho_a, rho_b,
                                                           gravity[0] * rx + gravity[1] * ry + gravity[2] * rz,
                                                           rho0, tait_b, gamma)
                    drho += diffusion.diffusion_contribution(constants.delta_h_c0, psi, rx * gx + ry * gy + rz * gz,
                                                             r2, eta2, m_b, rho_b)
    if fluid_a:
        ax += gravity[0]
        ay += gravity[1]
        az += gravity[2]
    rates.acceleration[a, 0] = ax
    rates.acceleration[a, 1] = ay
    rates.acceleration[a, 2] = az
    rates.density_rate[a] = drho
    eps = constants.xsph_eps
    rates.xsph_velocity[a, 0] = eps * sx
    rates.xsph_velocity[a, 1] = eps * sy
    rates.xsph_velocity[a, 2] = eps * sz
    rates.signal_speed[a] = c_a + mu_max if interacting else 0.0
