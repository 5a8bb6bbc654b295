"""Checks run every step. A failed check stops the run with a message that
names the cause, the step and the simulated time; fluid that leaves the
domain is removed and counted, never silently."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from fsi.config import DomainBounds, GuardLimits
from fsi.sph.particles import ParticleKind, ParticleState


FLUID = int(ParticleKind.FLUID)


class SimulationBlowUp(RuntimeError):
    """The run became unphysical; `cause` names why."""

    def __init__(self, cause: str, step: int, time_s: float):
        self.cause = cause
        self.step = step
        self.time_s = time_s
        super().__init__(f"simulation stopped at step {step}, t = {time_s:.6g} s: {cause}")


def check_time_step(dt: float, limits: GuardLimits, step: int, time_s: float) -> None:
    if not np.isfinite(dt):
        raise SimulationBlowUp(f"time step is not finite (dt = {dt})", step, time_s)
    if dt < limits.min_time_step_s:
        raise SimulationBlowUp(
            f"time step collapsed: dt = {dt:.3e} s is below the minimum {limits.min_time_step_s:.3e} s "
            "(forces or velocities have grown without bound)", step, time_s)


def check_state(state: ParticleState, rho0: float, limits: GuardLimits, step: int, time_s: float) -> None:
    for name in ("position", "velocity", "density"):
        values = getattr(state, name)
        bad = ~np.isfinite(values)
        if bad.any():
            rows = np.flatnonzero(bad.reshape(len(values), -1).any(axis=1))
            raise SimulationBlowUp(
                f"non-finite {name} (NaN or inf) in {len(rows)} particle(s), first index {rows[0]}",
                step, time_s)
    fluid = np.flatnonzero(state.kind == ParticleKind.FLUID)
    if len(fluid):
        ratio = state.density[fluid] / rho0
        low, high = limits.density_band
        lowest, highest = int(np.argmin(ratio)), int(np.argmax(ratio))
        if ratio[lowest] < low or ratio[highest] > high:
            worst = lowest if ratio[lowest] < low else highest
            row = fluid[worst]
            # where it happened: what to look at in the last frame written
            x, y, z = state.position[row]
            raise SimulationBlowUp(
                f"density out of band: fluid rho/rho0 = {ratio[worst]:.4f} outside [{low}, {high}] "
                f"(particle {state.identity[row]} at x, y, z = {x:.4g}, {y:.4g}, {z:.4g} m; "
                "speed of sound too low for the flow, or particles colliding)", step, time_s)


def exclude_out_of_band_fluid(state: ParticleState, rho0: float, limits: GuardLimits, excluded_so_far: int,
                              initial_fluid: int, step: int, time_s: float) -> dict[str, np.ndarray] | None:
    """Drop fluid particles whose density left the band (DualSPHysics's
    RhopOut) while they stay within limits.excluded_fluid_fraction of the
    initial fluid; returns the dropped particles' identity, position and
    density (None when none). Beyond the allowance the run stops, naming
    the count."""
    if limits.excluded_fluid_fraction <= 0.0:
        return None
    low, high = limits.density_band
    ratio = state.density / rho0
    out = (state.kind == ParticleKind.FLUID) & ((ratio < low) | (ratio > high))
    count = int(out.sum())
    if not count:
        return None
    allowed = limits.excluded_fluid_fraction * initial_fluid
    if excluded_so_far + count > allowed:
        raise SimulationBlowUp(
            f"{excluded_so_far + count} fluid particles have left the density band [{low}, {high}] rho0, "
            f"more than the {limits.excluded_fluid_fraction:.1%} of the fluid that may be excluded "
            "(speed of sound too low for the flow, or particles colliding)", step, time_s)
    dropped = {"identity": state.identity[out].copy(), "position_m": state.position[out].copy(),
               "density_kg_m3": state.density[out].copy()}
    state.keep(~out)
    return dropped


@dataclass(frozen=True)
class Container:
    """An open-topped tank: the box its walls enclose [inner_lower_m,
    inner_upper_m] (m) and the walls' thickness (m); or, with solid, a fixed
    solid block filling [inner_lower_m, inner_upper_m] (thickness 0), which
    fluid is never inside either."""

    inner_lower_m: np.ndarray
    inner_upper_m: np.ndarray
    wall_thickness_m: float
    solid: bool = False

    def inside_walls(self, position: np.ndarray, dp: float, dim: int) -> np.ndarray:
        """Mask of the points deeper than half a spacing into the floor or a
        side wall, or below the walls' crest: past the first layer of wall
        particles, where no fluid particle can be unless it is leaking
        through (above the crest, water that overtops is not a leak)."""
        return points_in_walls(position, [self], 0.5 * dp, dim)


def points_in_walls(position: np.ndarray, containers, margin_m: float, dim: int) -> np.ndarray:
    """Mask of the points (M, 3) [m] in a container's walls: below their
    top by more than margin_m [m], within their outer faces, and past an
    inner face by more than margin_m; a negative margin_m takes in the
    points closer than |margin_m| to an inner face or the top from outside
    as well."""
    inside = np.empty(len(position), dtype=bool)
    _inside_walls_mask(np.ascontiguousarray(position, dtype=np.float64), container_table(containers), margin_m,
                       dim, inside)
    return inside


def fluid_inside_walls(state: ParticleState, containers, dp: float, dim: int) -> np.ndarray:
    """Identities of the fluid particles found inside a container's walls."""
    if not containers:
        return np.zeros(0, dtype=np.int64)
    fluid = np.flatnonzero(state.kind == ParticleKind.FLUID)
    position = state.position[fluid]
    leaking = np.zeros(len(fluid), dtype=bool)
    for container in containers:
        leaking |= container.inside_walls(position, dp, dim)
    return state.identity[fluid[leaking]]


def remove_escaped_fluid(state: ParticleState, domain: DomainBounds | None) -> int:
    """Drop fluid particles outside the domain box; returns how many."""
    if domain is None:
        return 0
    escaped = domain.outside(state.position) & (state.kind == ParticleKind.FLUID)
    count = int(escaped.sum())
    if count:
        state.keep(~escaped)
    return count


def check_bodies(names, states, domain: DomainBounds, step: int, time_s: float) -> None:
    """A body whose state is not finite, or whose centre of mass has left the
    domain, ends the run (its particles would be lost with it)."""
    lower = np.asarray(domain.lower_m)
    upper = np.asarray(domain.upper_m)
    for name, state in zip(names, states):
        values = np.concatenate([state.position_m, state.orientation_wxyz, state.linear_velocity_m_s,
                                 state.angular_velocity_rad_s])
        if not np.all(np.isfinite(values)):
            raise SimulationBlowUp(f"body {name!r} has a non-finite state", step, time_s)
        if np.any(state.position_m < lower) or np.any(state.position_m > upper):
            raise SimulationBlowUp(f"body {name!r} left the domain at {state.position_m.tolist()} m", step, time_s)


def container_table(containers) -> np.ndarray:
    """(C, 8) rows inner_lower (3), inner_upper (3), wall thickness [m] and
    1 for a solid block, 0 for a tank, as the Numba checks below take them."""
    rows = [np.concatenate([c.inner_lower_m, c.inner_upper_m, [c.wall_thickness_m, float(c.solid)]])
            for c in containers]
    return np.array(rows, dtype=np.float64).reshape(len(rows), 8)


@njit(cache=True, inline="always")
def _inside_walls(position, i, containers, c, margin, dim):
    """Container.inside_walls for point i and container row c: below the
    walls' top, within their outer faces, and past the inner ones by margin;
    for a solid block, deeper than margin inside each of its faces."""
    if containers[c, 7] > 0.5:
        for d in range(3):
            if dim == 2 and d == 1:
                continue
            if not containers[c, d] + margin < position[i, d] < containers[c, 3 + d] - margin:
                return False
        return True
    t = containers[c, 6]
    # the walls' crest counts as a face: water that overtops and rests on it is not past the
    # crest's row of particles (measured: 10 particles on the far wall's crest, 0.05-0.2 dp below
    # its level, counted as leaked in dambreak_box3d with free-slip mDBC at dp 0.017 m)
    if position[i, 2] > containers[c, 5] - margin or position[i, 2] < containers[c, 2] - t:
        return False
    within = True
    past = position[i, 2] < containers[c, 2] - margin
    for d in range(0, 2 if dim == 3 else 1):
        x = position[i, d]
        within = within and containers[c, d] - t <= x <= containers[c, 3 + d] + t
        past = past or x < containers[c, d] - margin or x > containers[c, 3 + d] + margin
    return within and past


@njit(cache=True, parallel=True)
def _inside_walls_mask(position, containers, margin, dim, inside):
    for i in prange(position.shape[0]):
        inside[i] = False
        for c in range(containers.shape[0]):
            if _inside_walls(position, i, containers, c, margin, dim):
                inside[i] = True
                break


@njit(cache=True, parallel=True)
def _scan(position, velocity, density, kind, domain_lower, domain_upper, check_domain, rho0, low, high,
          containers, margin, dim):
    """One pass over the particles: how many are non-finite, and how many
    fluid particles are out of the domain, out of the density band, or
    inside a container's walls (the mask of Container.inside_walls)."""
    nonfinite = 0
    escaped = 0
    out_of_band = 0
    leaking = 0
    for i in prange(position.shape[0]):
        finite = math.isfinite(density[i])
        for d in range(3):
            finite = finite and math.isfinite(position[i, d]) and math.isfinite(velocity[i, d])
        if not finite:
            nonfinite += 1
            continue
        if kind[i] != FLUID:
            continue
        ratio = density[i] / rho0
        if ratio < low or ratio > high:
            out_of_band += 1
        if check_domain:
            for d in range(3):
                if position[i, d] < domain_lower[d] or position[i, d] > domain_upper[d]:
                    escaped += 1
                    break
        for c in range(containers.shape[0]):
            if _inside_walls(position, i, containers, c, margin, dim):
                leaking += 1
                break
    return nonfinite, escaped, out_of_band, leaking


def needs_attention(state: ParticleState, rho0: float, limits: GuardLimits, domain: DomainBounds | None,
                    containers: np.ndarray, dp: float, dim: int) -> bool:
    """Whether any per-step check has something to report or remove; when
    not (nearly every step), the detailed checks above can be skipped."""
    low, high = limits.density_band
    lower = np.asarray(domain.lower_m if domain is not None else (0.0, 0.0, 0.0), dtype=np.float64)
    upper = np.asarray(domain.upper_m if domain is not None else (0.0, 0.0, 0.0), dtype=np.float64)
    counts = _scan(state.position, state.velocity, state.density, state.kind, lower, upper, domain is not None,
                   rho0, low, high, containers, 0.5 * dp, dim)
    return any(counts)
