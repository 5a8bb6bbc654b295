"""Checks of a built case before any compute: each failure is one ConfigError
naming the bad value and how to fix it.

They catch what the parameter types cannot see alone: particles and bodies
outside the domain, bodies overlapping walls or each other at the start, a
speed of sound too low for the water the scene holds, a 2D case with
particles off its plane, and a scene too large for the machine's memory.
What is legal but beyond the resolution (a body that would float on less
than one particle spacing of water) is a ResolutionWarning instead.
"""
from __future__ import annotations

import math
import os
import warnings

import numpy as np

from fsi.config import ConfigError
from fsi.sph.particles import ParticleKind

#: bytes of memory per particle a run needs at its peak: the state (157 B),
#: the rates (64 B), the neighbour grid (22 B), the pair list (4 B a listed
#: pair: about 400 B in 3D), the integrator's copies and the writer's
#: buffers; `fsi bench` measures 527 B per particle above the runtime at 1e6
#: 3D particles, 220 B in 2D (docs/performance.md)
BYTES_PER_PARTICLE = 1000
#: how much of the available memory a run may plan to take
MEMORY_SHARE = 0.8
#: hydrostatic compression g H / c0^2 allowed by the weakly compressible limit
MAX_HYDROSTATIC_COMPRESSION = 0.01


class ResolutionWarning(UserWarning):
    """The case runs, but dp is too coarse for part of what it models."""


def proc_kib_field_bytes(path: str, field: str) -> int | None:
    """A 'Field:  N kB' line of a Linux /proc file, in bytes; None where the
    file or the field is missing."""
    try:
        with open(path) as table:
            for line in table:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def available_memory_bytes() -> int:
    """MemAvailable from /proc/meminfo, else the physical memory."""
    available = proc_kib_field_bytes("/proc/meminfo", "MemAvailable")
    return available if available is not None else os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def check_case(case, memory_bytes: int | None = None) -> None:
    """Every check below, in order; the first failure raises."""
    check_plane(case)
    check_inside_domain(case)
    check_sound_speed(case)
    check_bodies_clear(case)
    check_periodic(case)
    check_open_boundaries(case)
    check_damping_zones(case)
    check_memory(case, memory_bytes)
    warn_light_bodies(case)


def check_plane(case) -> None:
    p = case.parameters
    if p.dim == 2:
        off = np.abs(case.state.position[:, 1]) > 1e-12
        if off.any():
            raise ConfigError(f"case {case.name!r} is 2D (x-z plane) but {int(off.sum())} particles have y != 0 "
                              f"(first at y = {case.state.position[off][0, 1]:.4g} m): build it with dim=3, "
                              "or place everything at y = 0")
        moving = np.abs(case.state.velocity[:, 1]) > 0.0
        if moving.any():
            # the 2D pair loop has no y components at all (fsi.sph.rates): a y velocity would go unseen
            raise ConfigError(f"case {case.name!r} is 2D (x-z plane) but {int(moving.sum())} particles have a "
                              f"y velocity (first {float(case.state.velocity[moving][0, 1]):.4g} m/s): give them "
                              "velocities in x and z only")
    else:
        fluid = case.state.fluid
        if fluid.any() and np.ptp(case.state.position[fluid, 1]) < 0.5 * p.particle_spacing_m:
            raise ConfigError(f"case {case.name!r} is 3D but its fluid is one particle thick in y: "
                              "a scene that is a plane is a 2D case (dim=2)")


def check_inside_domain(case) -> None:
    outside = case.domain.outside(case.state.position)
    if outside.any():
        first = case.state.position[outside][0]
        kinds = sorted({ParticleKind(k).name.lower() for k in case.state.kind[outside]})
        raise ConfigError(f"{int(outside.sum())} particles ({', '.join(kinds)}) start outside the domain "
                          f"{list(case.domain.lower_m)} - {list(case.domain.upper_m)} m, the first at "
                          f"{first.round(6).tolist()} m: enlarge the domain or move them in")
    for spec in case.bodies:
        centre = np.asarray(spec.initial_state.position_m)
        if case.domain.outside(centre[None])[0]:
            raise ConfigError(f"body {spec.name!r} starts outside the domain at {centre.tolist()} m")


def check_sound_speed(case) -> None:
    """The hydrostatic head alone compresses the water by g H / c0^2 (Tait,
    B = c0^2 rho0 / gamma); the weakly compressible limit wants <= 1 %, i.e.
    c0 >= 10 sqrt(g H). Bodies launched at speed V want c0 >= 10 V."""
    p = case.parameters
    fluid = case.state.fluid
    if not fluid.any():
        return
    # the head builds up along gravity, but not along a periodic axis (a
    # body force along a periodic channel drives a flow, fsi.validation.poiseuille)
    gravity = np.array(p.gravity_m_s2, dtype=float)
    for axis in getattr(case, "periodic", ()):
        gravity[axis.axis] = 0.0
    g = float(np.linalg.norm(gravity))
    if g == 0.0:
        return
    height = float(np.ptp(case.state.position[fluid] @ (gravity / g))) + p.particle_spacing_m
    c0 = p.sound_speed_m_s
    compression = g * height / c0 ** 2
    if compression > MAX_HYDROSTATIC_COMPRESSION:
        needed = math.sqrt(g * height / MAX_HYDROSTATIC_COMPRESSION)
        raise ConfigError(f"speed of sound {c0:g} m/s is too low for {height:.3g} m of water: its weight alone "
                          f"compresses it by {compression:.1%} (the weakly compressible limit is 1 %); "
                          f"set sound_speed_m_s >= {needed:.3g} (10 sqrt(g H)), or dam_break_sound_speed(H) "
                          "for a dam break")
    for spec in case.bodies:
        speed = float(np.linalg.norm(spec.initial_state.linear_velocity_m_s))
        if c0 < 10 * speed:
            raise ConfigError(f"speed of sound {c0:g} m/s is below 10 x the {speed:g} m/s of body {spec.name!r}: "
                              f"set sound_speed_m_s >= {10 * speed:.3g}")


def check_bodies_clear(case) -> None:
    """No particle of a wall, a structure or another body may lie inside a
    body's mesh: particles sit dp/2 inside their own surface, so solids that
    merely touch pass, and one sunk deeper than dp/2 into another fails."""
    if not case.bodies:
        return                  # and trimesh need not be loaded
    from fsi.build.solids import overlapping
    state = case.state
    solid = state.kind != ParticleKind.FLUID
    for index, spec in enumerate(case.bodies):
        mine = (state.kind == ParticleKind.BODY_BOUNDARY) & (state.group == index)
        others = np.flatnonzero(solid & ~mine)
        inside = others[overlapping(spec.geometry, state.position[others], 0.0, case.parameters.dim)]
        if len(inside):
            other = inside[0]
            if state.kind[other] == ParticleKind.BODY_BOUNDARY:
                what = f"body {case.bodies[state.group[other]].name!r}"
            else:
                what = "a wall or structure"
            raise ConfigError(f"body {spec.name!r} overlaps {what} at the start ({len(inside)} of its particles "
                              f"inside it, e.g. at {state.position[other].round(4).tolist()} m): move it clear, "
                              "touching at most")


def check_periodic(case) -> None:
    """Periodic axes (fsi.sph.periodic) on a lattice that closes at the
    seam, with nothing solid across them and no body at their faces."""
    periodic = getattr(case, "periodic", None)
    if not periodic:
        return
    from fsi.sph.periodic import periodic_problems
    p = case.parameters
    problems = periodic_problems(periodic, case.state, p.particle_spacing_m, p.support_radius_m, p.dim,
                                 {i: spec.name for i, spec in enumerate(case.bodies)})
    if problems:
        raise ConfigError(f"case {case.name!r}: " + "; ".join(problems))


def check_open_boundaries(case) -> None:
    """Inlets and outlets inside the domain, not combined with periodic axes."""
    boundaries = getattr(case, "open_boundaries", None)
    if not boundaries:
        return
    from fsi.build.open_boundaries import open_boundary_problems
    problems = open_boundary_problems(boundaries, case.domain, getattr(case, "periodic", None))
    if problems:
        raise ConfigError(f"case {case.name!r}: " + "; ".join(problems))


def check_damping_zones(case) -> None:
    """No body inside a damping zone: the zone would brake the water about
    it (and a body's motion is the backend's to damp)."""
    zones = getattr(case, "damping_zones", None)
    body = case.state.kind == ParticleKind.BODY_BOUNDARY
    if not zones or not body.any():
        return
    for zone in zones:
        inside = zone.reduction(case.state.position[body]) > 0.0
        if inside.any():
            group = int(case.state.group[body][inside][0])
            raise ConfigError(f"case {case.name!r}: body {case.bodies[group].name!r} lies in the damping zone "
                              f"from {list(zone.start_m)} to {list(zone.end_m)} m ({int(inside.sum())} of its "
                              "particles): move the zone past the body, or the body out of it")


def estimated_draft_m(spec, dim: int, rho0: float) -> float | None:
    """The draft at which a body lighter than the water floats, taken as
    (rho_body / rho0) x its height (exact for an upright prism); None for a
    body as dense as the water or denser, or without a closed mesh."""
    mesh = spec.geometry
    if mesh is None or not getattr(mesh, "is_watertight", False):
        return None
    extents = mesh.bounds[1] - mesh.bounds[0]
    volume = float(mesh.volume) / (float(extents[1]) if dim == 2 else 1.0)     # per metre of depth in 2D
    if volume <= 0:
        return None
    density = spec.mass.mass_kg / volume
    return density / rho0 * float(extents[2]) if density < rho0 else None


def warn_light_bodies(case) -> None:
    """A body whose draft is under one particle spacing rides on the kernel
    support of the surface particles: its draft and motion are not resolved
    (docs/stability.md, very light bodies)."""
    p = case.parameters
    for spec in case.bodies:
        draft = estimated_draft_m(spec, p.dim, p.reference_density_kg_m3)
        if draft is not None and draft < p.particle_spacing_m:
            warnings.warn(f"body {spec.name!r} would float with a draft of about {draft:.3g} m, less than "
                          f"dp = {p.particle_spacing_m:g} m: the water cannot resolve it (it rides on the "
                          f"surface particles' kernel); use dp <= {draft / 3:.3g} m", ResolutionWarning,
                          stacklevel=3)


def check_memory(case, memory_bytes: int | None = None) -> None:
    available = memory_bytes if memory_bytes is not None else available_memory_bytes()
    needed = case.state.count * BYTES_PER_PARTICLE
    if needed > MEMORY_SHARE * available:
        raise ConfigError(f"case {case.name!r} has {case.state.count:,} particles and needs about "
                          f"{needed / 2**30:.1f} GiB, more than {MEMORY_SHARE:.0%} of the "
                          f"{available / 2**30:.1f} GiB available: use a coarser dp or a smaller scene")
