"""The built-in backend's contact impulses over one sub-step, compiled:
projected Gauss-Seidel over the contact points, normal spring-dashpot and
Coulomb friction (the model is in adapters/builtin.py's docstring).

Arrays, world frame, SI units; B bodies, C contact points:
    first, second      (C,) body pushed along +normal, and along -normal (-1: static geometry)
    arm_first, arm_second (C, 3) m, contact point minus each body's centre of mass
    normal             (C, 3) unit
    spring_impulse     (C,) N s, k d h;  damping_h (C,) kg, c h;  friction (C,) mu
    normal_total, tangent_total (C,), (C, 3) N s: the warm start in, the solution out
    inverse_mass       (B,) 1/kg;  translation_free, rotation_free (B, 3) 1 or 0 per world axis
    inverse_inertia    (B, 3, 3) 1/(kg m^2), world
    velocity, angular_momentum (B, 3) m/s, kg m^2/s: updated in place
    received, received_angular (B, 3) N s, N m s about the centre of mass: each body's
                       contact impulse, added to
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def solve_contacts(first, second, arm_first, arm_second, normal, spring_impulse, damping_h, friction,
                   normal_total, tangent_total, inverse_mass, translation_free, rotation_free, inverse_inertia,
                   velocity, angular_momentum, received, received_angular, iterations, tolerance):
    """Apply the warm start, then pass over the contacts, each row's normal
    then its friction impulse with the others held, until no impulse
    changed by more than tolerance x the largest normal impulse (at most
    `iterations` passes)."""
    count = first.shape[0]
    along_normal = np.empty(count)
    for c in range(count):
        along_normal[c] = _contact_inverse_mass(c, normal[c], first, second, arm_first, arm_second, inverse_mass,
                                                translation_free, inverse_inertia)
        _exchange(c, normal_total[c] * normal[c] + tangent_total[c], first, second, arm_first, arm_second,
                  inverse_mass, translation_free, rotation_free, velocity, angular_momentum, received,
                  received_angular)
    for _ in range(iterations):
        change = 0.0
        for c in range(count):
            # the spring-dashpot J = k d h - c h v_n, v_n after every impulse so far (J >= 0)
            approach = dot(_relative_velocity(c, first, second, arm_first, arm_second, inverse_inertia, velocity,
                                              angular_momentum), normal[c])
            total = (spring_impulse[c] - damping_h[c] * approach + damping_h[c] * along_normal[c] * normal_total[c]) \
                / (1.0 + damping_h[c] * along_normal[c])
            total = max(0.0, total)
            step = total - normal_total[c]
            normal_total[c] = total
            _exchange(c, step * normal[c], first, second, arm_first, arm_second, inverse_mass, translation_free,
                      rotation_free, velocity, angular_momentum, received, received_angular)
            change = max(change, abs(step))
            # Coulomb: remove the sliding velocity at the point, within mu x the normal impulse
            relative = _relative_velocity(c, first, second, arm_first, arm_second, inverse_inertia, velocity,
                                          angular_momentum)
            sliding = relative - dot(relative, normal[c]) * normal[c]
            speed = math.sqrt(dot(sliding, sliding))
            target = tangent_total[c].copy()
            if speed > 1e-12:
                direction = sliding / speed
                inverse = _contact_inverse_mass(c, direction, first, second, arm_first, arm_second, inverse_mass,
                                                translation_free, inverse_inertia)
                if inverse > 0:
                    target = target - direction * (speed / inverse)
            target = within_friction_cone(target, friction[c] * normal_total[c])
            step_tangent = target - tangent_total[c]
            tangent_total[c] = target
            _exchange(c, step_tangent, first, second, arm_first, arm_second, inverse_mass, translation_free,
                      rotation_free, velocity, angular_momentum, received, received_angular)
            change = max(change, math.sqrt(dot(step_tangent, step_tangent)))
        if change <= tolerance * normal_total.max():
            break


@njit(cache=True)
def warm_start(pairs, points, sizes, normal, friction, h, warm_pairs, warm_points, warm_normal_n, warm_tangent_n,
               normal_total, tangent_total):
    """Start each contact from the force found at the nearest point of the
    same pair one sub-step before, if within 5 % of its first body's size
    (`sizes`); the others start from zero. Forces in N, impulses over h."""
    for c in range(pairs.shape[0]):
        normal_total[c] = 0.0
        tangent_total[c] = 0.0
        nearest = -1
        distance = np.inf
        for w in range(warm_pairs.shape[0]):
            if warm_pairs[w, 0] != pairs[c, 0] or warm_pairs[w, 1] != pairs[c, 1]:
                continue
            gap = warm_points[w] - points[c]
            d = math.sqrt(dot(gap, gap))
            if d < distance:
                nearest, distance = w, d
        if nearest < 0 or distance > 0.05 * sizes[c]:
            continue
        total = max(0.0, warm_normal_n[nearest]) * h
        tangent = warm_tangent_n[nearest] * h
        tangent = tangent - dot(tangent, normal[c]) * normal[c]
        normal_total[c] = total
        tangent_total[c] = within_friction_cone(tangent, friction[c] * total)


@njit(cache=True)
def within_friction_cone(tangent, limit):
    """A tangential impulse cut back to at most limit = mu x the normal impulse."""
    norm = math.sqrt(dot(tangent, tangent))
    return tangent * (limit / norm) if norm > limit else tangent


@njit(cache=True)
def dot(a, b):
    """a . b for two 3-vectors (np.dot would call BLAS for three numbers)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _times(matrix, vector):
    """matrix (3, 3) times vector (3,), without a BLAS call for three numbers."""
    return np.array([dot(matrix[0], vector), dot(matrix[1], vector), dot(matrix[2], vector)])


@njit(cache=True)
def cross(a, b):
    """a x b for two 3-vectors."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def _point_velocity(body, arm, inverse_inertia, velocity, angular_momentum):
    if body < 0:
        return np.zeros(3)
    return velocity[body] + cross(_times(inverse_inertia[body], angular_momentum[body]), arm)


@njit(cache=True)
def _relative_velocity(c, first, second, arm_first, arm_second, inverse_inertia, velocity, angular_momentum):
    """Velocity of the first body's point over the second's."""
    return (_point_velocity(first[c], arm_first[c], inverse_inertia, velocity, angular_momentum)
            - _point_velocity(second[c], arm_second[c], inverse_inertia, velocity, angular_momentum))


@njit(cache=True)
def _contact_inverse_mass(c, direction, first, second, arm_first, arm_second, inverse_mass, translation_free,
                          inverse_inertia):
    """Contact c's inverse effective mass along `direction`: both bodies' at the point."""
    return (_inverse_mass_along(first[c], arm_first[c], direction, inverse_mass, translation_free, inverse_inertia)
            + _inverse_mass_along(second[c], arm_second[c], direction, inverse_mass, translation_free,
                                  inverse_inertia))


@njit(cache=True)
def _inverse_mass_along(body, arm, direction, inverse_mass, translation_free, inverse_inertia):
    """The body's inverse effective mass at the point along `direction` (0 for static geometry)."""
    if body < 0:
        return 0.0
    moment = cross(arm, direction)
    return (dot(direction, translation_free[body] * direction) * inverse_mass[body]
            + dot(moment, _times(inverse_inertia[body], moment)))


@njit(cache=True)
def _exchange(c, impulse, first, second, arm_first, arm_second, inverse_mass, translation_free, rotation_free,
              velocity, angular_momentum, received, received_angular):
    """+impulse on the first body at the contact, -impulse on the second; tallied."""
    a = first[c]
    turn = cross(arm_first[c], impulse)
    velocity[a] += translation_free[a] * impulse * inverse_mass[a]
    angular_momentum[a] += rotation_free[a] * turn
    received[a] += impulse
    received_angular[a] += turn
    b = second[c]
    if b >= 0:
        turn = cross(arm_second[c], impulse)
        velocity[b] -= translation_free[b] * impulse * inverse_mass[b]
        angular_momentum[b] -= rotation_free[b] * turn
        received[b] -= impulse
        received_angular[b] -= turn
