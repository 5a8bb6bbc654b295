"""Wave generation by a piston or a flap paddle: prescribed motions
(fsi.bodies.motion) for a boundary block at the end of a flume.

Regular waves, first order (Biesel 1951, as in Dean & Dalrymple 1991,
Sec. 6.3): for water depth d and wave number k from the linear dispersion
relation omega^2 = g k tanh(k d), a piston of stroke S makes waves of height
    H / S = 2 (cosh(2 k d) - 1) / (sinh(2 k d) + 2 k d).
The paddle moves as X(t) = r(t) (S / 2) sin(omega t), with a ramp
r(t) = (1 - cos(pi t / T_r)) / 2 over the first T_r so the start is gentle.

Solitary wave (Goring 1978): the paddle follows the water under the wave,
    dX/dt = c eta(X, t) / (d + eta(X, t)),
    eta = H sech^2(kappa (c (t - t0) - X)),  kappa = sqrt(3 H / (4 d^3)),
    c = sqrt(g (d + H)),
integrated here with RK4 on a fine table; t0 puts the crest 3.8 / kappa
upstream at t = 0, where eta is 0.2 % of H, and the stroke tends to
S = 2 H / (kappa d).

Flap hinged at a height l above the bottom (the same linear theory, Dean &
Dalrymple 1991, Sec. 6.3, for a paddle whose displacement falls linearly
from the surface to the hinge): with S the stroke at the still water level,
    H / S = 4 sinh(kd) [sinh(kd) - (cosh(kd) - cosh(kl)) / (k (d - l))] / (sinh(2kd) + 2kd),
which for l = 0 is their bottom-hinged flap. The flap turns about its hinge
(the y axis) by theta(t) = r(t) atan((S / 2) / (d - l)) sin(omega t).
A flap driven by a measured paddle signal (FlapFromSeries) takes the
horizontal displacement X(t) of the paddle at a stated height above its
hinge, as a wave flume's position sensor gives it: theta = atan(X / arm).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fsi.bodies.rotation import from_rotation_vector
from fsi.bodies.types import BodyState
from fsi.config import ConfigError


def wave_number(period_s: float, depth_m: float, gravity_m_s2: float = 9.81) -> float:
    """k [1/m] of the linear dispersion relation omega^2 = g k tanh(k d) (Newton)."""
    if not (period_s > 0 and depth_m > 0):
        raise ConfigError(f"wave period and depth must be positive, got T = {period_s}, d = {depth_m}")
    omega = 2 * math.pi / period_s
    k = omega * omega / gravity_m_s2 / math.sqrt(math.tanh(omega * omega * depth_m / gravity_m_s2))
    for _ in range(50):
        f = gravity_m_s2 * k * math.tanh(k * depth_m) - omega * omega
        df = gravity_m_s2 * (math.tanh(k * depth_m) + k * depth_m / math.cosh(k * depth_m) ** 2)
        step = f / df
        k -= step
        if abs(step) < 1e-14 * k:
            break
    return k


def piston_height_to_stroke(k_m: float, depth_m: float) -> float:
    """Biesel's H / S for a piston."""
    kd2 = 2 * k_m * depth_m
    return 2 * (math.cosh(kd2) - 1) / (math.sinh(kd2) + kd2)


def _set_wave_number_and_stroke(paddle, height_to_stroke) -> None:
    """A regular-wave paddle's wave_number_m and stroke_m, found once from
    its height, period and depth; height_to_stroke(k) its H / S."""
    if not paddle.wave_height_m > 0:
        raise ConfigError(f"wave height must be positive, got {paddle.wave_height_m}")
    k = wave_number(paddle.period_s, paddle.depth_m, paddle.gravity_m_s2)
    object.__setattr__(paddle, "wave_number_m", k)
    object.__setattr__(paddle, "stroke_m", paddle.wave_height_m / height_to_stroke(k))


def _ramp(time_s: float, ramp_s: float) -> tuple[float, float]:
    """r(t) = (1 - cos(pi t / T_r)) / 2 over the first T_r, and its rate."""
    if time_s >= ramp_s:
        return 1.0, 0.0
    return (0.5 * (1 - math.cos(math.pi * time_s / ramp_s)),
            0.5 * math.pi / ramp_s * math.sin(math.pi * time_s / ramp_s))


@dataclass(frozen=True)
class PistonRegularWaves:
    """Piston paddle for first-order regular waves of height H and period T
    in water of depth d; the paddle's rest position is the reference point."""

    wave_height_m: float
    period_s: float
    depth_m: float
    ramp_s: float | None = None           # default: two periods
    gravity_m_s2: float = 9.81
    reference_point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: [1/m] and [m], found once (state() is called several times a step)
    wave_number_m: float = field(default=0.0, init=False, repr=False, compare=False)
    stroke_m: float = field(default=0.0, init=False, repr=False, compare=False)

    def __post_init__(self):
        _set_wave_number_and_stroke(self, lambda k: piston_height_to_stroke(k, self.depth_m))

    def state(self, time_s: float) -> BodyState:
        omega = 2 * math.pi / self.period_s
        half_stroke = 0.5 * self.stroke_m
        ramp, ramp_rate = _ramp(time_s, self.ramp_s if self.ramp_s is not None else 2 * self.period_s)
        x = ramp * half_stroke * math.sin(omega * time_s)
        u = half_stroke * (ramp_rate * math.sin(omega * time_s) + ramp * omega * math.cos(omega * time_s))
        return BodyState(position_m=np.asarray(self.reference_point_m) + np.array([x, 0.0, 0.0]),
                         linear_velocity_m_s=np.array([u, 0.0, 0.0]))


@dataclass(frozen=True)
class GoringSolitaryWave:
    """Piston paddle for a solitary wave of height H in depth d (Goring 1978);
    still before start_s and after the stroke."""

    wave_height_m: float
    depth_m: float
    start_s: float = 0.0
    gravity_m_s2: float = 9.81
    reference_point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _table: tuple = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        if not (self.wave_height_m > 0 and self.depth_m > 0):
            raise ConfigError(f"solitary wave height and depth must be positive, got H = {self.wave_height_m}, "
                              f"d = {self.depth_m}")
        if self.wave_height_m > 0.6 * self.depth_m:
            raise ConfigError(f"a solitary wave of H/d = {self.wave_height_m / self.depth_m:.2f} breaks "
                              "(H/d <= 0.6 for Goring's paddle)")
        object.__setattr__(self, "_table", self._integrate())

    @property
    def kappa_m(self) -> float:
        return math.sqrt(3 * self.wave_height_m / (4 * self.depth_m ** 3))

    @property
    def celerity_m_s(self) -> float:
        return math.sqrt(self.gravity_m_s2 * (self.depth_m + self.wave_height_m))

    @property
    def duration_s(self) -> float:
        return self._table[0][-1]

    def _velocity(self, x: float, t: float, t0: float) -> float:
        eta = self.wave_height_m / math.cosh(self.kappa_m * (self.celerity_m_s * (t - t0) - x)) ** 2
        return self.celerity_m_s * eta / (self.depth_m + eta)

    def _integrate(self):
        kappa, c = self.kappa_m, self.celerity_m_s
        t0 = 3.8 / (kappa * c)
        times = np.linspace(0.0, 2 * t0 + 2 * self.wave_height_m / (kappa * self.depth_m) / c, 4001)
        x = np.zeros(len(times))
        for i in range(1, len(times)):
            t, dt, xi = times[i - 1], times[i] - times[i - 1], x[i - 1]
            k1 = self._velocity(xi, t, t0)
            k2 = self._velocity(xi + 0.5 * dt * k1, t + 0.5 * dt, t0)
            k3 = self._velocity(xi + 0.5 * dt * k2, t + 0.5 * dt, t0)
            k4 = self._velocity(xi + dt * k3, t + dt, t0)
            x[i] = xi + dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        return times, x, t0

    @property
    def stroke_m(self) -> float:
        return float(self._table[1][-1])

    def state(self, time_s: float) -> BodyState:
        times, x, t0 = self._table
        t = time_s - self.start_s
        if t <= 0 or t >= times[-1]:
            position = 0.0 if t <= 0 else x[-1]
            velocity = 0.0
        else:
            position = float(np.interp(t, times, x))
            velocity = self._velocity(position, t, t0)
        return BodyState(position_m=np.asarray(self.reference_point_m) + np.array([position, 0.0, 0.0]),
                         linear_velocity_m_s=np.array([velocity, 0.0, 0.0]))


def flap_height_to_stroke(k_m: float, depth_m: float, hinge_height_m: float = 0.0) -> float:
    """H / S of a flap hinged hinge_height_m above the bottom, S its stroke at the still water level."""
    if not 0 <= hinge_height_m < depth_m:
        raise ConfigError(f"a flap's hinge must lie between the bottom and the surface, "
                          f"got {hinge_height_m} m in {depth_m} m of water")
    kd = k_m * depth_m
    arm = depth_m - hinge_height_m
    shape = math.sinh(kd) - (math.cosh(kd) - math.cosh(k_m * hinge_height_m)) / (k_m * arm)
    return 4 * math.sinh(kd) * shape / (math.sinh(2 * kd) + 2 * kd)


def _turned_about_y(hinge_m, angle_rad: float, rate_rad_s: float) -> BodyState:
    """The pose of a flap turned by angle about the y axis through its hinge (positive: its top towards +x)."""
    return BodyState(position_m=np.asarray(hinge_m, dtype=float),
                     orientation_wxyz=from_rotation_vector(np.array([0.0, angle_rad, 0.0])),
                     angular_velocity_rad_s=np.array([0.0, rate_rad_s, 0.0]))


@dataclass(frozen=True)
class FlapRegularWaves:
    """Flap paddle for first-order regular waves of height H and period T in
    water of depth d, hinged at hinge_m (x, y, z) [m], which lies
    hinge_m[2] - bottom_z_m above the bottom; the reference point is the
    hinge, and the paddle's particles turn about it."""

    wave_height_m: float
    period_s: float
    depth_m: float
    hinge_m: tuple[float, float, float]
    bottom_z_m: float = 0.0
    ramp_s: float | None = None           # default: two periods
    gravity_m_s2: float = 9.81
    #: [1/m] and [m] (S, the stroke at the still water level), found once
    wave_number_m: float = field(default=0.0, init=False, repr=False, compare=False)
    stroke_m: float = field(default=0.0, init=False, repr=False, compare=False)

    def __post_init__(self):
        _set_wave_number_and_stroke(self, lambda k: flap_height_to_stroke(k, self.depth_m, self.hinge_height_m))

    @property
    def reference_point_m(self) -> tuple[float, float, float]:
        return tuple(self.hinge_m)

    @property
    def hinge_height_m(self) -> float:
        return self.hinge_m[2] - self.bottom_z_m

    def state(self, time_s: float) -> BodyState:
        omega = 2 * math.pi / self.period_s
        ramp, ramp_rate = _ramp(time_s, self.ramp_s if self.ramp_s is not None else 2 * self.period_s)
        amplitude = math.atan(0.5 * self.stroke_m / (self.depth_m - self.hinge_height_m))
        angle = ramp * amplitude * math.sin(omega * time_s)
        rate = amplitude * (ramp_rate * math.sin(omega * time_s) + ramp * omega * math.cos(omega * time_s))
        return _turned_about_y(self.hinge_m, angle, rate)


@dataclass(frozen=True, eq=False)
class FlapFromSeries:
    """A flap hinged at hinge_m (x, y, z) [m], driven by a measured paddle
    signal: times_s (T,) s rising, and position_m (T,) m, the paddle's
    horizontal displacement arm_m above the hinge (positive towards +x).
    Between samples X is interpolated linearly, before the first and after
    the last it is held; the angular velocity is that of the interpolant.
    from_csv reads the two columns of a CSV file."""

    hinge_m: tuple[float, float, float]
    arm_m: float
    times_s: np.ndarray = field(repr=False)
    position_m: np.ndarray = field(repr=False)

    def __post_init__(self):
        t = np.asarray(self.times_s, dtype=float)
        x = np.asarray(self.position_m, dtype=float)
        if t.ndim != 1 or t.shape != x.shape or len(t) < 2:
            raise ConfigError(f"a paddle series needs matching times and positions, at least two of each; "
                              f"got {t.shape} and {x.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
            raise ConfigError("a paddle series holds a time or a position that is not a finite number")
        if np.any(np.diff(t) <= 0):
            at = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise ConfigError(f"a paddle series' times must rise: row {at + 1} ({t[at + 1]} s) follows {t[at]} s")
        if not self.arm_m > 0:
            raise ConfigError(f"the paddle's measuring height above its hinge (arm_m) must be positive, "
                              f"got {self.arm_m}")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "position_m", x)

    @classmethod
    def from_csv(cls, path, hinge_m, arm_m: float, time_column: str | int = 0, position_column: str | int = 1,
                 position_scale: float = 1.0) -> "FlapFromSeries":
        """The series from a CSV file with a header row; columns by name or
        index; position_scale converts the position column to metres."""
        path = Path(path)
        try:
            with path.open(newline="") as handle:
                rows = list(csv.reader(handle))
        except OSError as error:
            raise ConfigError(f"paddle series {str(path)!r} cannot be read: {error.strerror or error}") from None
        if len(rows) < 3:
            raise ConfigError(f"paddle series {str(path)!r} needs a header row and at least two rows of data")
        header = [name.strip() for name in rows[0]]

        def index(column) -> int:
            if isinstance(column, int):
                if not 0 <= column < len(header):
                    raise ConfigError(f"paddle series {str(path)!r} has {len(header)} columns, not {column + 1}")
                return column
            if column not in header:
                raise ConfigError(f"paddle series {str(path)!r} has no column {column!r}; its columns: "
                                  f"{', '.join(header)}")
            return header.index(column)
        ti, xi = index(time_column), index(position_column)
        try:
            data = np.array([[float(row[ti]), float(row[xi])] for row in rows[1:] if row])
        except (ValueError, IndexError):
            raise ConfigError(f"paddle series {str(path)!r}: a row whose time or position is not a number") from None
        return cls(tuple(hinge_m), arm_m, data[:, 0], position_scale * data[:, 1])

    @property
    def reference_point_m(self) -> tuple[float, float, float]:
        return tuple(self.hinge_m)

    def displacement_m(self, time_s: float) -> float:
        return float(np.interp(time_s, self.times_s, self.position_m))

    def state(self, time_s: float) -> BodyState:
        t, x = self.times_s, self.position_m
        position = self.displacement_m(time_s)
        if t[0] <= time_s < t[-1]:
            i = int(np.searchsorted(t, time_s, side="right")) - 1
            speed = (x[i + 1] - x[i]) / (t[i + 1] - t[i])
        else:
            speed = 0.0
        arm = self.arm_m
        # theta = atan(X / arm): d theta / dt = arm dX/dt / (arm^2 + X^2)
        return _turned_about_y(self.hinge_m, math.atan(position / arm), arm * speed / (arm * arm + position * position))
