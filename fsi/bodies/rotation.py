"""Unit quaternions for rigid-body orientation.

Convention used everywhere in fsi: q = (w, x, y, z), scalar first, and q
rotates body-frame vectors into the world frame: v_world = R(q) v_body.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def normalised(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    norm = float(np.linalg.norm(q))
    if not math.isfinite(norm) or norm == 0.0:
        raise ValueError(f"quaternion {q.tolist()} has no direction (norm {norm})")
    return q / norm


def multiply(p, q) -> np.ndarray:
    """Hamilton product p q (apply q first, then p)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ])


#: multiply for compiled callers (arrays of 4 only)
multiply_compiled = njit(cache=True)(multiply)


def conjugate(q) -> np.ndarray:
    """The inverse rotation of a unit quaternion."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def to_matrix(q) -> np.ndarray:
    """(3, 3) rotation matrix R(q), body to world."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def from_rotation_vector(rotation_vector) -> np.ndarray:
    """Quaternion of a rotation by |phi| about phi / |phi| (exact exponential map)."""
    phi = np.asarray(rotation_vector, dtype=float)
    angle = float(np.linalg.norm(phi))
    if angle < 1e-12:
        # second-order series keeps the map smooth through zero
        q = np.array([1.0 - angle * angle / 8.0, *(0.5 * phi)])
        return q / np.linalg.norm(q)
    axis = phi / angle
    return np.array([math.cos(0.5 * angle), *(math.sin(0.5 * angle) * axis)])


def from_matrix(matrix) -> np.ndarray:
    """Quaternion (w, x, y, z) with w >= 0 of a rotation matrix."""
    m = np.asarray(matrix, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q = normalised(q)
    return q if q[0] >= 0 else -q


def angle_between(p, q) -> float:
    """Rotation angle [rad] that takes orientation p to orientation q."""
    dot = abs(float(np.dot(normalised(p), normalised(q))))
    return 2.0 * math.acos(min(1.0, dot))
