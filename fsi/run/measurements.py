"""Measurements taken during a run, the instruments of a flume or a basin:
wave gauges and water depth over a region, pressure probes, the load on a
fixed structure, tracer particles.

Each instrument samples the particles at an instant and returns named arrays
(one row of its time series), and reduces its whole series to headline
numbers at the end. All arrays are SI; forces and moments are per metre of
depth in 2D. The scene runner (fsi.run.scene) samples every instrument at the
scene's sample interval and writes each series to the run's HDF5 file under
/series/NAME.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from fsi.sph.interpolation import GAUGE_STEP, free_surface_elevation
from fsi.sph.neighbors import CellList
from fsi.run.probes import pressure_at

class Measurement(Protocol):
    name: str

    def sample(self, simulation, cells: CellList) -> dict[str, np.ndarray]:
        """One row of the series at the simulation's present time; `cells` is
        a neighbour grid of the present positions with cell size 2h."""

    def headline(self, series: dict[str, np.ndarray]) -> dict[str, float]:
        """Headline numbers from the whole series (columns stacked along time)."""


@dataclass
class SurfaceGauges:
    """Free-surface elevation [m] on vertical lines at (x, y) (wave gauges),
    and the water depth above the ground under each. Several lines along a
    promenade or a slope give the maximum depth over that region, or the
    run-up (the highest wet elevation on a slope). A dry line reads NaN
    elevation and zero depth.

    columns_xy  (G, 2) m, the lines' x and y (y = 0 in 2D)
    ground_z_m  (G,) m, the ground under each line (where depth is counted from)
    top_z_m     float m, the top of every line (above any expected splash)
    """

    name: str
    columns_xy: np.ndarray
    ground_z_m: np.ndarray
    top_z_m: float

    def __post_init__(self):
        self.columns_xy = np.atleast_2d(np.asarray(self.columns_xy, dtype=float))
        self.ground_z_m = np.broadcast_to(np.asarray(self.ground_z_m, dtype=float), (len(self.columns_xy),)).copy()

    @classmethod
    def wave_gauge(cls, name: str, x_m: float, ground_z_m: float, top_z_m: float, y_m: float = 0.0):
        return cls(name, [[x_m, y_m]], [ground_z_m], top_z_m)

    @classmethod
    def along(cls, name: str, x_from_m: float, x_to_m: float, spacing_m: float, ground_z_m, top_z_m: float,
              y_m: float = 0.0):
        """Lines every spacing_m from x_from_m to x_to_m; ground_z_m a number
        or a function of x (a slope)."""
        x = np.arange(x_from_m, x_to_m + 0.5 * spacing_m, spacing_m)
        ground = ground_z_m(x) if callable(ground_z_m) else np.full(len(x), float(ground_z_m))
        return cls(name, np.stack([x, np.full(len(x), y_m)], axis=1), ground, top_z_m)

    def sample(self, simulation, cells: CellList) -> dict[str, np.ndarray]:
        elevation = free_surface_elevation(simulation.state, cells, simulation.fluid_rates.constants, self.columns_xy,
                                           self.ground_z_m, np.full(len(self.columns_xy), self.top_z_m),
                                           GAUGE_STEP * simulation.parameters.particle_spacing_m)
        depth = np.where(np.isnan(elevation), 0.0, np.maximum(elevation - self.ground_z_m, 0.0))
        return {"elevation_m": elevation, "depth_m": depth}

    def headline(self, series) -> dict[str, float]:
        elevation = series["elevation_m"]
        wet = np.isfinite(elevation)
        return {f"{self.name}_max_elevation_m": float(np.max(elevation[wet])) if wet.any() else float("nan"),
                f"{self.name}_max_depth_m": float(np.max(series["depth_m"]))}


@dataclass
class FloorClearance:
    """How far above a floor the water runs [m]: per sample, the lowest
    fluid particle of each column (2 dp x 2 dp in plan) of the box
    lower_m..upper_m, less floor_z_m, and the median over the columns
    (NaN where fewer than `minimum_columns` hold fluid). A particle rests
    dp/2 above a wall's surface; DBC's gap over a dry floor lifts a thin
    sheet to about 2 dp.

    lower_m, upper_m  (3,) m, the box over the floor; floor_z_m m, the
    floor's surface; clearance_m (1,) per sample. headline: the median of
    the samples from `after_s` on, in m and in dp."""

    name: str
    lower_m: tuple
    upper_m: tuple
    floor_z_m: float
    after_s: float = 0.0
    minimum_columns: int = 5
    _dp: float = field(default=float("nan"), repr=False)

    def sample(self, simulation, cells: CellList) -> dict[str, np.ndarray]:
        state = simulation.state
        dp = self._dp = simulation.parameters.particle_spacing_m
        position = state.position[state.fluid]
        inside = np.all((position >= np.asarray(self.lower_m)) & (position <= np.asarray(self.upper_m)), axis=1)
        position = position[inside]
        clearance = np.nan
        if len(position):
            column = np.floor(position[:, :2] / (2.0 * dp)).astype(np.int64)
            _, which = np.unique(column, axis=0, return_inverse=True)
            lowest = np.full(which.max() + 1, np.inf)
            np.minimum.at(lowest, which.ravel(), position[:, 2])
            if len(lowest) >= self.minimum_columns:
                clearance = float(np.median(lowest)) - self.floor_z_m
        return {"clearance_m": np.array([clearance])}

    def headline(self, series) -> dict[str, float]:
        clearance = series["clearance_m"][:, 0]
        later = clearance[(series["time_s"] >= self.after_s) & np.isfinite(clearance)]
        median = float(np.median(later)) if later.size else float("nan")
        return {f"{self.name}_median_m": median, f"{self.name}_median_dp": median / self._dp}


@dataclass
class PressureProbes:
    """Pressure [Pa] at fixed points: an SPH interpolation over the fluid
    (fsi.run.probes.pressure_at)."""

    name: str
    points_m: np.ndarray

    def __post_init__(self):
        self.points_m = np.atleast_2d(np.asarray(self.points_m, dtype=float))

    def sample(self, simulation, cells: CellList) -> dict[str, np.ndarray]:
        return {"pressure_pa": pressure_at(self.points_m, simulation, cells)}

    def headline(self, series) -> dict[str, float]:
        return {f"{self.name}_max_pressure_pa": float(np.max(series["pressure_pa"]))}


@dataclass
class StructureLoad:
    """Force [N] and moment [N m] of the fluid on a named fixed structure
    (CaseBuilder.add_structure / add_boundary_block with a name), or on
    several together: the sum over their boundary particles of m_k f_k (seed
    Eq. 14, as for a body), the moment about `moment_point_m`. Per metre of
    depth in 2D."""

    name: str
    structure: str | tuple[str, ...]
    moment_point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _identities: np.ndarray = field(default=None, repr=False)

    def sample(self, simulation, cells: CellList) -> dict[str, np.ndarray]:
        if self._identities is None:
            names = (self.structure,) if isinstance(self.structure, str) else self.structure
            known = simulation.case.structures
            missing = [n for n in names if n not in known]
            if missing:
                raise KeyError(f"no structure named {missing[0]!r}; named: {', '.join(known) or 'none'}")
            self._identities = np.concatenate([known[n] for n in names])
        state = simulation.state
        rates = simulation.rates
        if rates is None or len(rates.acceleration) != state.count:
            nan = np.full(3, np.nan)
            return {"force_n": nan, "moment_nm": nan}
        members = np.isin(state.identity, self._identities)
        force = state.forces(rates.acceleration, members)
        arm = state.position[members] - np.asarray(self.moment_point_m)
        return {"force_n": force.sum(axis=0), "moment_nm": np.cross(arm, force).sum(axis=0)}

    def headline(self, series) -> dict[str, float]:
        force = series["force_n"]
        finite = np.all(np.isfinite(force), axis=1)
        magnitude = np.linalg.norm(force[finite], axis=1)
        return {f"{self.name}_max_force_n": float(magnitude.max()) if magnitude.size else float("nan"),
                f"{self.name}_max_horizontal_force_n": float(np.abs(force[finite, 0]).max())
                if magnitude.size else float("nan")}


@dataclass
class Tracers:
    """Positions [m] of chosen fluid particles (seed Fig. 3), followed by
    identity through reordering; a tracer that left the domain reads NaN."""

    name: str
    identities: np.ndarray

    @classmethod
    def in_box(cls, name: str, case, lower_m, upper_m, count: int, seed: int = 0):
        """`count` fluid particles drawn (with the given seed) from those
        starting inside the box [lower_m, upper_m]."""
        state = case.state
        inside = state.fluid & np.all((state.position >= np.asarray(lower_m) - 1e-12)
                                      & (state.position <= np.asarray(upper_m) + 1e-12), axis=1)
        candidates = state.identity[inside]
        if len(candidates) == 0:
            raise ValueError(f"tracers {name!r}: no fluid particle starts inside {list(lower_m)} - {list(upper_m)}")
        chosen = np.random.default_rng(seed).choice(candidates, size=min(count, len(candidates)), replace=False)
        return cls(name, np.sort(chosen))

    def sample(self, simulation, cells: CellList) -> dict[str, np.ndarray]:
        state = simulation.state
        row_of = np.full(int(max(state.identity.max(initial=0), self.identities.max(initial=0))) + 1, -1)
        row_of[state.identity] = np.arange(state.count)
        rows = row_of[self.identities]
        position = np.full((len(self.identities), 3), np.nan)
        present = rows >= 0
        position[present] = state.position[rows[present]]
        return {"position_m": position}

    def headline(self, series) -> dict[str, float]:
        position = series["position_m"]
        travel = np.linalg.norm(position[-1] - position[0], axis=1)
        travel = travel[np.isfinite(travel)]
        return {f"{self.name}_mean_travel_m": float(travel.mean()) if travel.size else float("nan")}


@dataclass
class BodyGaps:
    """Gaps [m] between the surfaces of free bodies, and between each body
    and the fixed walls: the nearest pair of their boundary particles, less
    dp (each layer sits dp/2 inside its surface). A gap at or below
    `contact_gap_dp` x dp counts as contact: the particles are then within
    2 dp, well inside the kernel support where the DBC repulsion acts.

    body_gap_m (B, B), wall_gap_m (B,)."""

    name: str
    contact_gap_dp: float = 1.0
    _dp: float = field(default=float("nan"), repr=False)

    def sample(self, simulation, cells: CellList) -> dict[str, np.ndarray]:
        from scipy.spatial import cKDTree
        from fsi.sph.particles import ParticleKind
        state = simulation.state
        dp = self._dp = simulation.parameters.particle_spacing_m
        count = simulation.coupling.body_count
        on_body = [np.flatnonzero((state.kind == ParticleKind.BODY_BOUNDARY) & (state.group == i))
                   for i in range(count)]
        trees = [cKDTree(state.position[members]) for members in on_body]
        walls = state.position[state.kind == ParticleKind.FIXED_BOUNDARY]
        wall_tree = cKDTree(walls) if len(walls) else None
        body_gap = np.full((count, count), np.inf)
        wall_gap = np.full(count, np.inf)
        for i in range(count):
            for j in range(i + 1, count):
                distance, _ = trees[j].query(state.position[on_body[i]], k=1)
                body_gap[i, j] = body_gap[j, i] = distance.min() - dp
            if wall_tree is not None:
                distance, _ = wall_tree.query(state.position[on_body[i]], k=1)
                wall_gap[i] = distance.min() - dp
        return {"body_gap_m": body_gap, "wall_gap_m": wall_gap}

    def contacts(self, series) -> list[tuple[int, int, float]]:
        """(i, j, first time [s]) of every body pair that came into contact."""
        limit = self.contact_gap_dp * self._dp
        gap, time = series["body_gap_m"], series["time_s"]
        pairs = []
        for i in range(gap.shape[1]):
            for j in range(i + 1, gap.shape[2]):
                touching = np.flatnonzero(gap[:, i, j] <= limit)
                if touching.size:
                    pairs.append((i, j, float(time[touching[0]])))
        return pairs

    def headline(self, series) -> dict[str, float]:
        gap = series["body_gap_m"]
        finite = gap[np.isfinite(gap)]
        return {f"{self.name}_min_body_gap_m": float(finite.min()) if finite.size else float("nan"),
                f"{self.name}_min_wall_gap_m": float(np.min(series["wall_gap_m"])),
                f"{self.name}_body_pairs_in_contact": len(self.contacts(series)),
                f"{self.name}_bodies_touching_walls": int(np.count_nonzero(
                    np.min(series["wall_gap_m"], axis=0) <= self.contact_gap_dp * self._dp))}


class Recorder:
    """Observer that samples `measure(simulation) -> dict` every `interval_s`
    of simulated time (and at t = 0): a validation case's time series."""

    def __init__(self, measure, interval_s: float):
        self.measure = measure
        self.interval_s = interval_s
        self.rows: list[dict] = []
        self._next = 0.0

    def __call__(self, simulation) -> None:
        if simulation.time_s >= self._next - 1e-12:
            row = {"time_s": simulation.time_s}
            row.update(self.measure(simulation))
            self.rows.append(row)
            self._next += self.interval_s

    def checkpoint_state(self) -> dict:
        return {"rows": self.rows, "next": self._next}

    def restore_state(self, state: dict) -> None:
        self.rows, self._next = state["rows"], state["next"]

    def column(self, name: str) -> np.ndarray:
        return np.array([row[name] for row in self.rows])

    def columns(self) -> dict[str, np.ndarray]:
        return {name: self.column(name) for name in self.rows[0]} if self.rows else {}
