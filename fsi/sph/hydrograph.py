"""What an open boundary is told to impose in time: a normal velocity and,
optionally, a water depth, each a constant, a function of time or a table
(a hydrograph, as a shallow-water flood model or a river gauge gives it),
interpolated linearly between its rows and held at its ends."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from fsi.config import ConfigError, require_positive


@dataclass(frozen=True)
class Hydrograph:
    """A table of the normal velocity u(t) [m/s] and, where given, the depth
    h(t) [m] at an open boundary.

    time_s          (T,) s, strictly increasing
    velocity_m_s    (T,) m/s, along the boundary's flow direction
    depth_m         (T,) m above the boundary's bottom, or None (not prescribed)
    """

    time_s: tuple
    velocity_m_s: tuple
    depth_m: tuple | None = None
    source: str = "table"

    def __post_init__(self):
        time = np.asarray(self.time_s, dtype=float)
        velocity = np.asarray(self.velocity_m_s, dtype=float)
        where = f"hydrograph {self.source}"
        if time.ndim != 1 or len(time) < 1 or velocity.shape != time.shape:
            raise ConfigError(f"{where}: time and velocity are columns of the same length (got {time.shape} and "
                              f"{velocity.shape})")
        if not (np.all(np.isfinite(time)) and np.all(np.isfinite(velocity))):
            raise ConfigError(f"{where}: a time or velocity is not a finite number")
        steps = np.diff(time)
        if np.any(steps <= 0):
            row = int(np.flatnonzero(steps <= 0)[0]) + 1
            raise ConfigError(f"{where}: time must increase from row to row, but row {row + 1} has t = {time[row]:g} s "
                              f"after t = {time[row - 1]:g} s")
        if self.depth_m is not None:
            depth = np.asarray(self.depth_m, dtype=float)
            if depth.shape != time.shape or not np.all(np.isfinite(depth)):
                raise ConfigError(f"{where}: the depth column has {depth.shape} values, or one that is not finite, "
                                  f"for {len(time)} times")
            if np.any(depth < 0):
                row = int(np.flatnonzero(depth < 0)[0])
                raise ConfigError(f"{where}: a depth cannot be negative, but row {row + 1} (t = {time[row]:g} s) "
                                  f"has h = {depth[row]:g} m")
            object.__setattr__(self, "depth_m", tuple(float(v) for v in depth))
        object.__setattr__(self, "time_s", tuple(float(v) for v in time))
        object.__setattr__(self, "velocity_m_s", tuple(float(v) for v in velocity))

    @classmethod
    def from_csv(cls, path, time_column: str = "t", velocity_column: str = "u",
                 depth_column: str | None = "h") -> "Hydrograph":
        """A hydrograph read from a CSV with a header row; depth_column None,
        or a file without that column when it is the default "h": no depth
        (the boundary takes its level from the fluid). Lines starting with #
        are comments."""
        path = Path(path)
        try:
            with open(path, newline="") as handle:
                rows = [row for row in csv.reader(line for line in handle if not line.lstrip().startswith("#"))
                        if row]
        except OSError as error:
            raise ConfigError(f"cannot read hydrograph {path}: {error.strerror or error}") from None
        if not rows:
            raise ConfigError(f"hydrograph {path} is empty: it needs a header row and at least one row of values")
        header = [name.strip() for name in rows[0]]
        needed = [time_column, velocity_column] + ([depth_column] if depth_column and depth_column != "h" else [])
        missing = [name for name in needed if name not in header]
        if missing:
            raise ConfigError(f"hydrograph {path} lacks the column(s) {missing}; its columns are {header}")
        use_depth = depth_column is not None and depth_column in header
        try:
            table = np.array([[float(value) for value in row] for row in rows[1:]], dtype=float).reshape(-1, len(header))
        except ValueError:
            raise ConfigError(f"hydrograph {path}: every value below the header must be a number") from None
        column = {name: table[:, i] for i, name in enumerate(header)}
        return cls(tuple(column[time_column]), tuple(column[velocity_column]),
                   tuple(column[depth_column]) if use_depth else None, source=str(path.name))

    @classmethod
    def flood_into_dry(cls, path, who: str) -> "Hydrograph":
        """A flood read from a CSV (from_csv) for a place that starts dry: it
        must carry its depth, since no water is there for an inlet to take
        its level from."""
        flood = cls.from_csv(path)
        if flood.depth_m is None:
            raise ConfigError(f"{who}: the hydrograph {path} needs a depth column h: the place starts dry, so "
                              "there is no water for the inlet to take its level from")
        return flood

    @classmethod
    def scenario_flood(cls, config, who: str) -> "Hydrograph":
        """A flood scenario's inlet flood at lab scale 1:config.scale (Froude):
        the CSV config.hydrograph_file (lab units) where one is given, else a
        rise to config.inflow_depth_full_m at config.inflow_velocity_full_m_s
        (full scale) over config.inflow_rise_s [s, lab]."""
        if config.hydrograph_file:
            return cls.flood_into_dry(config.hydrograph_file, who)
        require_positive(config, who, "inflow_depth_full_m", "inflow_velocity_full_m_s", "inflow_rise_s", "scale")
        return cls.rising(config.inflow_depth_full_m / config.scale,
                          config.inflow_velocity_full_m_s / math.sqrt(config.scale), config.inflow_rise_s)

    @classmethod
    def rising(cls, depth_m: float, velocity_m_s: float, rise_s: float, samples: int = 21) -> "Hydrograph":
        """A flood that rises from dry to depth_m [m] at velocity_m_s [m/s]
        over rise_s [s], half a cosine, and then holds."""
        for name, value in (("depth", depth_m), ("velocity", velocity_m_s), ("rise time", rise_s)):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"a rising flood's {name} must be positive, got {value!r}")
        t = np.linspace(0.0, rise_s, samples)
        rise = 0.5 * (1.0 - np.cos(np.pi * t / rise_s))
        return cls(tuple(t), tuple(rise * velocity_m_s), tuple(rise * depth_m), source="a rising flood")

    def velocity(self, time_s: float) -> float:
        return float(np.interp(time_s, self.time_s, self.velocity_m_s))

    def depth(self, time_s: float) -> float | None:
        return None if self.depth_m is None else float(np.interp(time_s, self.time_s, self.depth_m))


class Law:
    """A value in time, from a number, a function of t [s] or a Hydrograph
    column: `of(t)`; None stays None (not prescribed)."""

    def __init__(self, value, hydrograph_column: str | None = None, name: str = "value"):
        self.name = name
        self.constant = None
        self.function: Callable[[float], float] | None = None
        self.column: tuple | None = None          # a hydrograph's rows of this value (None: not a table)
        if isinstance(value, Hydrograph):
            velocity = hydrograph_column == "velocity"
            self.function = value.velocity if velocity else value.depth
            self.column = (value.velocity_m_s if velocity else value.depth_m) or ()
        elif callable(value):
            self.function = value
        elif value is not None:
            try:
                self.constant = float(value)
            except (TypeError, ValueError):
                raise ConfigError(f"{name} is a number, a function of time or a Hydrograph, got {value!r}") from None
            if not math.isfinite(self.constant):
                raise ConfigError(f"{name} must be finite, got {value!r}")

    @property
    def given(self) -> bool:
        return self.constant is not None or self.function is not None

    def of(self, time_s: float) -> float | None:
        if self.constant is not None:
            return self.constant
        if self.function is None:
            return None
        value = self.function(time_s)
        return None if value is None else float(value)

    def samples(self) -> np.ndarray:
        """Values it takes that a check before the run can see: the table's
        rows, or the function at t = 0."""
        if self.constant is not None:
            return np.array([self.constant])
        if self.column is not None:
            return np.asarray(self.column, dtype=float)
        if self.function is not None:
            value = self.function(0.0)
            return np.array([] if value is None else [value], dtype=float)
        return np.zeros(0)
