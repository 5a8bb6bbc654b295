"""Building inlet and outlet buffer zones (fsi.sph.open_boundary): the zone
from its box and flow direction, its input checked, and its first
particles, the box's lattice below the water level at t = 0."""
from __future__ import annotations

import math

import numpy as np

from fsi.build.boxes import cells_that_fit, lattice
from fsi.config import ConfigError
from fsi.sph.hydrograph import Hydrograph, Law
from fsi.sph.open_boundary import INLET, OUTLET, OpenBoundary

FLOW_DIRECTIONS = {"+x": (0, 1), "-x": (0, -1), "+y": (1, 1), "-y": (1, -1)}


def thinnest_buffer_m(parameters) -> float:
    """The thinnest buffer [m] a zone may have: whole spacings, at least a kernel support."""
    dp = parameters.particle_spacing_m
    return math.ceil(parameters.support_radius_m / dp) * dp


def make_open_boundary(role: str, lower, upper, flow: str, velocity_m_s, depth_m, parameters,
                       name: str, riemann_base=None) -> OpenBoundary:
    """The zone filling the box [lower, upper] (corners (3,) [m], filled from
    `lower` as a fluid block is), with the flow through it along `flow`
    ("+x", "-x", and in 3D "+y", "-y"). Each bad value is a ConfigError."""
    if flow not in FLOW_DIRECTIONS:
        raise ConfigError(f"{name}: flow is one of {sorted(FLOW_DIRECTIONS)} (the direction the water moves "
                          f"through the open plane), got {flow!r}")
    axis, direction = FLOW_DIRECTIONS[flow]
    dim, dp = parameters.dim, parameters.particle_spacing_m
    if dim == 2 and axis == 1:
        raise ConfigError(f"{name}: a 2D case lies in the x-z plane, so its flow is '+x' or '-x', got {flow!r}")
    lower = np.array(lower, dtype=float)
    upper = np.array(upper, dtype=float)
    if lower.shape != (3,) or upper.shape != (3,) or not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise ConfigError(f"{name}: its box corners are finite (x, y, z) points [m]")
    if dim == 2:
        lower[1] = upper[1] = 0.0
    for d in ([0, 2] if dim == 2 else [0, 1, 2]):
        if not upper[d] > lower[d]:
            raise ConfigError(f"{name}: its box {lower.tolist()} - {upper.tolist()} m is empty along axis {d}")
    layers = cells_that_fit(upper[axis] - lower[axis], dp)
    upper[axis] = lower[axis] + layers * dp                  # the buffer is whole lattice columns
    if layers * dp < parameters.support_radius_m * (1 - 1e-9):
        raise ConfigError(f"{name}: the buffer is {layers * dp:.4g} m thick along {flow[1]} ({layers} particles), "
                          f"thinner than the kernel support {parameters.support_radius_m:.4g} m: the fluid next "
                          f"to the plane would miss neighbours; make it at least "
                          f"{round(thinnest_buffer_m(parameters) / dp)} dp thick")
    velocity = Law(velocity_m_s, "velocity", f"{name}'s velocity_m_s") if role == INLET else Law(None)
    if isinstance(depth_m, Hydrograph):
        depth = Law(depth_m, "depth", f"{name}'s depth_m") if depth_m.depth_m is not None else Law(None)
    else:
        depth = Law(depth_m, None, f"{name}'s depth_m")
    if role == INLET:
        if not velocity.given:
            raise ConfigError(f"{name}: an inlet needs velocity_m_s (a number, a function of t or a Hydrograph)")
        least = velocity.samples()
        if len(least) and least.min() < 0.0:
            raise ConfigError(f"{name}: its inflow velocity {least.min():g} m/s points out of the domain (velocities "
                              f"are along the flow direction {flow!r} and must be >= 0); swap the zone for an "
                              "outlet, or turn its flow the other way")
    depths = depth.samples()
    if len(depths) and depths.min() < 0.0:
        raise ConfigError(f"{name}: a depth cannot be negative, got {depths.min():g} m")
    if len(depths) and depths.max() > upper[2] - lower[2] + 1e-9:
        raise ConfigError(f"{name}: its depth reaches {depths.max():g} m, above its box "
                          f"({upper[2] - lower[2]:g} m high): raise the box's top")
    if riemann_base is not None:
        try:
            base_velocity, base_depth = (float(v) for v in riemann_base)
        except (TypeError, ValueError):
            raise ConfigError(f"{name}: non_reflecting is (U0 [m/s], h0 [m]), the base flow, got {riemann_base!r}") \
                from None
        if depth.given:
            raise ConfigError(f"{name}: a non-reflecting outlet takes its level from the fluid; give depth_m or "
                              "non_reflecting, not both")
        if not (base_depth > 0 and np.isfinite(base_velocity)):
            raise ConfigError(f"{name}: non_reflecting's base depth must be positive, got {base_depth:g} m")
        riemann_base = (base_velocity, base_depth)
    return OpenBoundary(role, axis, direction, lower, upper, velocity, depth, name, riemann_base)


def initial_buffer_points(boundary: OpenBoundary, fluid_points: np.ndarray, parameters) -> np.ndarray:
    """(M, 3) m, the zone's particles at t = 0: its lattice below the level,
    the prescribed depth or the top of the fluid next to its plane."""
    dp, dim = parameters.particle_spacing_m, parameters.dim
    points = lattice(boundary.lower_m, boundary.upper_m, dp, dim)
    level = boundary.level_m(np.asarray(fluid_points, dtype=float).reshape(-1, 3), 0.0,
                             parameters.support_radius_m, dp)
    return points[points[:, 2] < level]


def open_boundary_problems(boundaries, domain, periodic) -> list[str]:
    """What is wrong with a case's open boundaries as built, one sentence each."""
    problems = []
    for boundary in boundaries:
        outside = domain.outside(np.array([boundary.lower_m, boundary.upper_m]))
        if outside.any():
            problems.append(f"{boundary.name} ({boundary.lower_m.tolist()} - {boundary.upper_m.tolist()} m) lies "
                            f"outside the domain {list(domain.lower_m)} - {list(domain.upper_m)} m")
    if boundaries and periodic:
        problems.append("open boundaries and periodic axes in one case are not supported: choose one")
    return problems


__all__ = ["INLET", "OUTLET", "FLOW_DIRECTIONS", "thinnest_buffer_m", "make_open_boundary", "initial_buffer_points",
           "open_boundary_problems"]
