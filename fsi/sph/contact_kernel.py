"""DBC contact of body particles with walls and other bodies: a pass of its
own over the awake body particles, out of the fluid pair loop (whose every
pair would otherwise test for it); see fsi.sph.rates for the physics."""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fsi.sph.kernels import kernel_and_gradient
from fsi.sph.neighbors import clipped_row_range, offset_in_cell, row_count, row_offsets
from fsi.sph.pair_kernel import is_awake_body, pair_coefficient, particle_scalars
from fsi.sph.particles import ParticleKind
from fsi.sph.terms.continuity import continuity_contribution
from fsi.sph.terms.eos import tait_pressure
from fsi.sph.terms.viscosity import mu

FLUID = int(ParticleKind.FLUID)
BODY = int(ParticleKind.BODY_BOUNDARY)
FIXED = int(ParticleKind.FIXED_BOUNDARY)
BUFFER = int(ParticleKind.BUFFER)


@njit(cache=True)
def awake_body_particles(kind, group, body_awake):
    """Indices of the particles that is_awake_body takes."""
    count = 0
    for a in range(kind.shape[0]):
        if is_awake_body(a, kind, group, body_awake):
            count += 1
    indices = np.empty(count, dtype=np.int64)
    count = 0
    for a in range(kind.shape[0]):
        if is_awake_body(a, kind, group, body_awake):
            indices[count] = a
            count += 1
    return indices


@njit(cache=True, parallel=True, fastmath=True)
def contact_rates(awake_body_particles, particles, grid, constants, pressure_only, rates):
    """DBC contact of awake body particles with the walls and the other
    bodies, each body particle's own sum over all its cells (the wall feels
    no reaction; it does not move): the continuity, pressure and viscosity
    terms of the fluid pairs, as floating particles feel the walls in
    DualSPHysics. Sets contact_acceleration and adds to density_rate and
    signal_speed after the fluid pairs.

    pressure_only (B,) bool per body group (RigidBodySpec.contact_by_particles
    False): such a body's particles take from the fixed walls' particles
    their pressure term alone, neither continuity (so a dry wall and the
    body never compress each other: no DBC repulsion holds the body off a
    floor its backend contact stands it on) nor viscosity, and nothing from
    other bodies. Under water the walls' particles carry the water's
    pressure, and the pairs complete the kernel of a body particle over a
    gap thinner than the support: under a car on a floor, two particles of
    water left its underfloor with 69 % of the hydrostatic lift."""
    position, velocity, density, mass, kind, group = particles
    cell_start, order, cell_of, shape, reach, origin, cell_size = (grid.cell_start, grid.order, grid.cell_of,
                                                                   grid.shape, grid.reach, grid.origin,
                                                                   grid.cell_size)
    h, support, alpha_d, kernel_id, eta2 = (constants.h, constants.support, constants.alpha_d, constants.kernel_id,
                                            constants.eta2)
    alpha_contact, tensile_inverse_w_dp = constants.alpha_visc_contact, constants.tensile_inverse_w_dp
    rho0, tait_b, gamma, c0 = constants.rho0, constants.tait_b, constants.gamma, constants.c0
    density_rate, signal_speed, contact_acceleration = (rates.density_rate, rates.signal_speed,
                                                        rates.contact_acceleration)
    support2 = support * support
    inverse_h = 1.0 / h
    inverse_cell_size = 1.0 / cell_size
    radius_cells = support * inverse_cell_size
    for i in prange(awake_body_particles.shape[0]):
        a = awake_body_particles[i]
        xa, ya, za, vxa, vya, vza, rho_a, p_a, c_a, tensile_a = particle_scalars(
            a, position, velocity, density, rho0, tait_b, gamma, c0, tensile_inverse_w_dp > 0.0)
        offset_x, offset_y, offset_z = offset_in_cell(xa, ya, za, origin, inverse_cell_size, shape, cell_of[a])
        only_pressure = group[a] < pressure_only.shape[0] and pressure_only[group[a]]
        cx = 0.0
        cy = 0.0
        cz = 0.0
        drho = 0.0
        mu_max = 0.0
        for row in range(row_count(shape, reach)):
            dy, dz = row_offsets(row, shape, reach)
            start, end = clipped_row_range(cell_start, shape, cell_of[a], offset_x, offset_y, offset_z,
                                           dy, dz, reach, radius_cells)
            for k in range(start, end):
                b = order[k]
                if kind[b] == FLUID or kind[b] == BUFFER or (kind[b] == BODY and group[b] == group[a]):
                    continue                      # the fluid's pairs are pair_rates'; its own body none; a buffer is water
                if only_pressure and kind[b] != FIXED:
                    continue
                rx = xa - position[b, 0]
                ry = ya - position[b, 1]
                rz = za - position[b, 2]
                r2 = rx * rx + ry * ry + rz * rz
                if r2 >= support2 or r2 < 1e-24:
                    continue
                w_ab, factor = kernel_and_gradient(math.sqrt(r2), inverse_h, alpha_d, kernel_id)
                gx = factor * rx
                gy = factor * ry
                gz = factor * rz
                vx = vxa
                vy = vya
                vz = vza
                if kind[b] != FIXED:
                    # a fixed wall's own velocity is zero: under free-slip mDBC its `velocity`
                    # is the fluid's mirrored (fsi.sph.terms.mdbc), which only fluid pairs are to see
                    vx -= velocity[b, 0]
                    vy -= velocity[b, 1]
                    vz -= velocity[b, 2]
                m_b = float(mass[b])
                rho_b = float(density[b])
                mu_ab = 0.0 if only_pressure else mu(vx * rx + vy * ry + vz * rz, r2, h, eta2)
                mu_max = max(mu_max, abs(mu_ab))
                coefficient = pair_coefficient(mu_ab, p_a, rho_a, c_a, tensile_a,
                                               tait_pressure(rho_b, rho0, tait_b, gamma), rho_b, w_ab,
                                               alpha_contact, tensile_inverse_w_dp, rho0, c0, gamma)
                if not only_pressure:
                    drho += continuity_contribution(m_b, vx * gx + vy * gy + vz * gz)
                cx -= m_b * coefficient * gx
                cy -= m_b * coefficient * gy
                cz -= m_b * coefficient * gz
        contact_acceleration[a, 0] = cx
        contact_acceleration[a, 1] = cy
        contact_acceleration[a, 2] = cz
        density_rate[a] += drho
        signal_speed[a] = max(signal_speed[a], mu_max)
