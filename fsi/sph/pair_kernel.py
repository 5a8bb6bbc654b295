"""The fused pair loop: every pair term of fsi.sph.terms evaluated
together, each pair once per step, into both particles' rows (the physics
and its equations: fsi.sph.rates); and the passes before and after it
(zeroing, and gravity, XSPH's epsilon and the sound speed)."""
from __future__ import annotations

import math

from numba import njit, prange

from fsi.sph.kernels import kernel_and_gradient
from fsi.sph.neighbors import clipped_row_range, earlier_row, offset_in_cell, row_count, row_offsets
from fsi.sph.particles import ParticleKind
from fsi.sph.terms import diffusion
from fsi.sph.terms.continuity import continuity_contribution
from fsi.sph.terms.eos import sound_speed, tait_pressure
from fsi.sph.terms.laminar import laminar_factor
from fsi.sph.terms.momentum import pressure_coefficient
from fsi.sph.terms.tensile import artificial_pressure, tensile_term
from fsi.sph.terms.viscosity import monaghan_pi, mu
from fsi.sph.terms.xsph import xsph_weight

FLUID = int(ParticleKind.FLUID)
BODY = int(ParticleKind.BODY_BOUNDARY)
FIXED = int(ParticleKind.FIXED_BOUNDARY)


@njit(cache=True, inline="always")
def interacts(a, kind, group, body_awake, wet, cell_of):
    """Whether particle a has anything to sum: fluid, an awake body particle
    (which also touches walls and other bodies), or a boundary particle with
    fluid within reach. A dry wall particle does not (boundary pairs do not
    interact)."""
    if kind[a] == FLUID or is_awake_body(a, kind, group, body_awake):
        return True
    return wet[cell_of[a]]


@njit(cache=True, inline="always")
def is_awake_body(a, kind, group, body_awake):
    """A body particle of an awake body (a group past body_awake's end counts as awake)."""
    return kind[a] == BODY and (group[a] >= body_awake.shape[0] or body_awake[group[a]])


@njit(cache=True, inline="always")
def particle_scalars(a, position, velocity, density, rho0, tait_b, gamma, c0, tensile_on):
    """What each pair of particle a reads of it: its position, its velocity in
    double (single-precision state, double arithmetic: fsi.sph.particles),
    its density, pressure (Eq. 8, from the density: no array kept), sound
    speed and Monaghan's R_a (0 where the correction is off)."""
    rho_a = float(density[a])
    p_a = tait_pressure(rho_a, rho0, tait_b, gamma)
    return (position[a, 0], position[a, 1], position[a, 2], float(velocity[a, 0]), float(velocity[a, 1]),
            float(velocity[a, 2]), rho_a, p_a, sound_speed(rho_a, rho0, c0, gamma),
            artificial_pressure(p_a, rho_a) if tensile_on else 0.0)


@njit(cache=True, parallel=True)
def zero_rates(acceleration, density_rate, xsph_sum, signal_speed, contact_acceleration):
    for i in prange(density_rate.shape[0]):
        for d in range(3):
            acceleration[i, d] = 0.0
            xsph_sum[i, d] = 0.0
        density_rate[i] = 0.0
        signal_speed[i] = 0.0                              # max |mu| until finish_rates
        if contact_acceleration.shape[0] > 0:
            for d in range(3):
                contact_acceleration[i, d] = 0.0


@njit(cache=True, inline="always")
def pair_coefficient(mu_ab, pressure_a, density_a, sound_a, tensile_a, pressure_b, density_b, w_ab, alpha,
                     tensile_inverse_w_dp, rho0, c0, gamma):
    """The momentum equation's pair coefficient, symmetric in a and b: Eq. 5's
    pressure term, Eq. 6's viscosity where the pair approaches (c_b only then),
    and Monaghan's tensile term where it is on (tensile_a its R_a)."""
    coefficient = pressure_coefficient(pressure_a, density_a, pressure_b, density_b)
    if mu_ab < 0.0 and alpha > 0.0:
        coefficient += monaghan_pi(mu_ab, sound_a, sound_speed(density_b, rho0, c0, gamma), density_a, density_b,
                                   alpha)
    if tensile_inverse_w_dp > 0.0:
        coefficient += tensile_term(tensile_a, artificial_pressure(pressure_b, density_b), w_ab * tensile_inverse_w_dp)
    return coefficient


@njit(cache=True, parallel=True, fastmath=True)
def pair_rates(particles, grid, tasks, listed, constants, laminar_nu, diffusion_id, y_axis, rates):
    """Adds each pair with fluid in it of one pass of tasks
    (FluidRates._passes) once, into both particles' rows: a task's particles
    take their neighbours later in the cell order within the task's partner
    range: from the later half of their cells, or, where listed (a
    fsi.sph.groups.ListedPairs) is given, from their rows of a
    fsi.sph.pair_list.PairList (grid.order then the list's own, and the
    grid's cells unused). particles, grid, constants and rates are the
    groups of fsi.sph.groups.
    listed, laminar_nu and diffusion_id are None where unused, and the
    loop is compiled without them; y_axis is None in a 2D run, whose
    particles all lie at y = 0 with no y velocity, and the loop is compiled
    without the y components (12-14 % of a 2D loop)."""
    position, velocity, density, mass, kind = (particles.position, particles.velocity, particles.density,
                                               particles.mass, particles.kind)
    cell_start, order, cell_of, shape, reach = grid.cell_start, grid.order, grid.cell_of, grid.shape, grid.reach
    origin, cell_size, wet = grid.origin, grid.cell_size, grid.wet
    h, support, alpha_d, kernel_id, eta2 = (constants.h, constants.support, constants.alpha_d, constants.kernel_id,
                                            constants.eta2)
    alpha_visc, alpha_visc_wall, tensile_inverse_w_dp = (constants.alpha_visc, constants.alpha_visc_wall,
                                                         constants.tensile_inverse_w_dp)
    delta_h_c0, rho0, tait_b, gamma, c0 = (constants.delta_h_c0, constants.rho0, constants.tait_b, constants.gamma,
                                           constants.c0)
    gravity = constants.gravity
    acceleration, density_rate, xsph_sum, signal_speed = (rates.acceleration, rates.density_rate,
                                                          rates.xsph_velocity, rates.signal_speed)
    support2 = support * support
    inverse_h = 1.0 / h
    tensile_on = tensile_inverse_w_dp > 0.0
    # the later half of a particle's cells: its own row on, in rows of x-neighbouring cells
    rows = 1 if listed is not None else row_count(shape, reach, True)
    inverse_cell_size = 1.0 / cell_size
    radius_cells = support * inverse_cell_size
    for t in prange(tasks.shape[0]):
        partner_from = tasks[t, 2]
        partner_end = tasks[t, 3]
        for ka in range(tasks[t, 0], tasks[t, 1]):
            a = order[ka]
            fluid_a = kind[a] == FLUID
            if listed is not None:
                if listed.counts[ka] == 0:
                    continue
            elif not (fluid_a or wet[cell_of[a]]):
                continue                                  # a dry boundary particle: no fluid pair
            xa, ya, za, vxa, vya, vza, rho_a, p_a, c_a, tensile_a = particle_scalars(
                a, position, velocity, density, rho0, tait_b, gamma, c0, tensile_on)
            offset_x, offset_y, offset_z = offset_in_cell(xa, ya, za, origin, inverse_cell_size, shape, cell_of[a])
            m_a = float(mass[a])
            ax = 0.0
            ay = 0.0
            az = 0.0
            drho = 0.0
            sx = 0.0
            sy = 0.0
            sz = 0.0
            mu_max = 0.0
            for row in range(rows):
                if listed is not None:
                    first = listed.row_start[ka]
                    stop = first + listed.counts[ka]
                else:
                    dy, dz = row_offsets(row, shape, reach, True)
                    if earlier_row(dy, dz):
                        continue                              # earlier rows of its own layer
                    start, end = clipped_row_range(cell_start, shape, cell_of[a], offset_x, offset_y, offset_z,
                                                   dy, dz, reach, radius_cells)
                    # its own pairs only: with later particles, in the task's partner range
                    first = max(start, ka + 1, partner_from)
                    stop = min(end, partner_end)
                for k in range(first, stop):
                    if listed is not None:
                        kb = listed.partners[k]               # rising: the task's range is one stretch
                        if kb < partner_from:
                            continue
                        if kb >= partner_end:
                            break
                        b = order[kb]
                    else:
                        b = order[k]
                        # boundary pairs do not interact (the list holds none); before the distance,
                        # since a boundary particle's candidates are mostly boundary too
                        if not fluid_a and kind[b] != FLUID:
                            continue
                    # the distance first: most candidates of the cells are beyond the support
                    rx = xa - position[b, 0]
                    ry = ya - position[b, 1] if y_axis is not None else 0.0
                    rz = za - position[b, 2]
                    r2 = rx * rx + ry * ry + rz * rz
                    if r2 >= support2 or r2 < 1e-24:      # outside the support, or on top of a
                        continue
                    fluid_b = kind[b] == FLUID
                    r = math.sqrt(r2)
                    w_ab, factor = kernel_and_gradient(r, inverse_h, alpha_d, kernel_id)
                    gx = factor * rx
                    gy = factor * ry
                    gz = factor * rz
                    vx = vxa - velocity[b, 0]
                    vy = vya - velocity[b, 1] if y_axis is not None else 0.0
                    vz = vza - velocity[b, 2]
                    m_b = float(mass[b])
                    rho_b = float(density[b])
                    v_dot_g = vx * gx + vy * gy + vz * gz      # the same from b's side: v_ba . grad_b W_ba
                    mu_ab = mu(vx * rx + vy * ry + vz * rz, r2, h, eta2)
                    mu_max = max(mu_max, abs(mu_ab))
                    coefficient = pair_coefficient(mu_ab, p_a, rho_a, c_a, tensile_a,
                                                   tait_pressure(rho_b, rho0, tait_b, gamma), rho_b, w_ab,
                                                   alpha_visc if fluid_a and fluid_b else alpha_visc_wall,
                                                   tensile_inverse_w_dp, rho0, c0, gamma)
                    # Eq. 5 and Eq. 7 (continuity); b's sums: grad_b W_ba = -g, v_ba = -v
                    ax -= m_b * coefficient * gx
                    ay -= m_b * coefficient * gy
                    az -= m_b * coefficient * gz
                    bx = m_a * coefficient * gx
                    by = m_a * coefficient * gy
                    bz = m_a * coefficient * gz
                    drho += continuity_contribution(m_b, v_dot_g)
                    drho_b = continuity_contribution(m_a, v_dot_g)
                    if laminar_nu is not None:
                        # Lo & Shao (2002) laminar viscosity, fluid-fluid and fluid-wall
                        lam = laminar_factor(laminar_nu, rx * gx + ry * gy + rz * gz, rho_a, rho_b, r2, eta2)
                        ax += m_b * lam * vx
                        ay += m_b * lam * vy
                        az += m_b * lam * vz
                        bx -= m_a * lam * vx
                        by -= m_a * lam * vy
                        bz -= m_a * lam * vz
                    if fluid_a and fluid_b:
                        # Eq. 9 (XSPH): sum m_b / rhobar v_ba W; W / rhobar is the same for both
                        weight = xsph_weight(1.0, rho_a, rho_b, w_ab)
                        sx -= m_b * weight * vx
                        sy -= m_b * weight * vy
                        sz -= m_b * weight * vz
                        xsph_sum[b, 0] += m_a * weight * vx
                        if y_axis is not None:
                            xsph_sum[b, 1] += m_a * weight * vy
                        xsph_sum[b, 2] += m_a * weight * vz
                        if diffusion_id is not None:
                            g_dot_r = gravity[0] * rx + gravity[1] * ry + gravity[2] * rz
                            r_dot_g = rx * gx + ry * gy + rz * gz
                            psi, psi_b = diffusion.density_differences(diffusion_id, rho_a, rho_b, g_dot_r,
                                                                       rho0, tait_b, gamma)
                            drho += diffusion.diffusion_contribution(delta_h_c0, psi, r_dot_g, r2, eta2, m_b, rho_b)
                            drho_b += diffusion.diffusion_contribution(delta_h_c0, psi_b, r_dot_g, r2, eta2,
                                                                       m_a, rho_a)
                    acceleration[b, 0] += bx
                    if y_axis is not None:
                        acceleration[b, 1] += by
                    acceleration[b, 2] += bz
                    density_rate[b] += drho_b
                    signal_speed[b] = max(signal_speed[b], abs(mu_ab))
            acceleration[a, 0] += ax
            acceleration[a, 1] += ay
            acceleration[a, 2] += az
            density_rate[a] += drho
            xsph_sum[a, 0] += sx
            xsph_sum[a, 1] += sy
            xsph_sum[a, 2] += sz
            signal_speed[a] = max(signal_speed[a], mu_max)


@njit(cache=True, parallel=True)
def finish_rates(particles, body_awake, grid, constants, rates):
    """Gravity (fluid), eps of XSPH, and the sound speed added to max |mu|
    (0 for a dry wall particle, which interacts with nothing and has no part
    in the time step)."""
    kind, group, density = particles.kind, particles.group, particles.density
    cell_of, wet = grid.cell_of, grid.wet
    rho0, c0, gamma, gravity, xsph_eps = constants.rho0, constants.c0, constants.gamma, constants.gravity, \
        constants.xsph_eps
    acceleration, xsph_velocity, signal_speed = rates.acceleration, rates.xsph_velocity, rates.signal_speed
    for a in prange(kind.shape[0]):
        if kind[a] == FLUID:
            for d in range(3):
                acceleration[a, d] += gravity[d]
        for d in range(3):
            xsph_velocity[a, d] *= xsph_eps
        if interacts(a, kind, group, body_awake, wet, cell_of):
            signal_speed[a] += sound_speed(float(density[a]), rho0, c0, gamma)
