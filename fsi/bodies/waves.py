"""Wave generation by a piston paddle: prescribed motions (fsi.bodies.motion) for a
boundary block at the end of a flume.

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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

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

    def __post_init__(self):
        if not self.wave_height_m > 0:
            raise ConfigError(f"wave height must be positive, got {self.wave_height_m}")
        wave_number(self.period_s, self.depth_m, self.gravity_m_s2)

    @property
    def wave_number_m(self) -> float:
        return wave_number(self.period_s, self.depth_m, self.gravity_m_s2)

    @property
    def stroke_m(self) -> float:
        return self.wave_height_m / piston_height_to_stroke(self.wave_number_m, self.depth_m)

    def state(self, time_s: float) -> BodyState:
        omega = 2 * math.pi / self.period_s
        ramp_s = self.ramp_s if self.ramp_s is not None else 2 * self.period_s
        half_stroke = 0.5 * self.stroke_m
        if time_s < ramp_s:
            ramp = 0.5 * (1 - math.cos(math.pi * time_s / ramp_s))
            ramp_rate = 0.5 * math.pi / ramp_s * math.sin(math.pi * time_s / ramp_s)
        else:
            ramp, ramp_rate = 1.0, 0.0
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
