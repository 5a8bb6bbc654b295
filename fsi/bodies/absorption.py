"""Active wave absorption at a piston paddle: the paddle corrects its motion
from the surface elevation in front of its face, so that a wave coming back
to it (reflected by a structure or the flume's end) leaves through it
instead of being reflected again (Schäffer & Klopman 2000, "Review of
multidirectional active wave absorption methods", J. Waterway, Port,
Coastal, Ocean Eng. 126(2):88-97, Sec. 2; the AWAS of Altomare et al. 2017
in DualSPHysics is the shallow-water form of the same feedback).

The paddle's transfer function C (the elevation at its gauge per unit of
its velocity, a complex number at the design frequency) is measured, not
taken from linear theory: a paddle in a particle model makes a wave that
differs from linear theory's, the more so the coarser the particles, and an
absorber that compares the water with linear theory's wave reads the
difference as a returned wave. Over `calibration_periods` periods after its
ramp, before anything can have come back, the paddle fits the elevation at
its gauge as eta = alpha u + beta omega X + const (u its velocity, X its
displacement, in quadrature): C = alpha - i beta.

Then, each step, the paddle takes out of the elevation at its gauge the
part its own motion makes (target and correction together, by C); what is
left is the wave coming in and its reflection from the paddle as from a
fixed wall, 2 cos(k x0) eta_in (a standing wave, x0 the gauge's distance
from the face). The correction is the motion whose own wave cancels that
reflection:

    alpha u_c + beta omega X_c = -eta_in(t - k x0 / omega)

(the outgoing wave at the gauge lags the face by k x0; a causal delay, kept
as a short history), an equation for the correction's displacement X_c with
u_c = dX_c/dt. Subtracting the correction's own wave from the reading, not
only the target's, matters: Schäffer & Klopman's u_c = -G (eta - eta_target)
has the correction's wave inside eta, a loop of gain G |C| = 1 closed over
the few steps the water takes to answer the paddle; in wave_absorption2d's
flume it left about twice the re-reflection of the form above (its figures:
docs/validation.md). The correction's displacement
is drawn back to zero over drift_time_s so that the paddle does not creep.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fsi.bodies.types import BodyState
from fsi.bodies.waves import PistonRegularWaves
from fsi.config import ConfigError


@dataclass(eq=False)
class AbsorbingPiston:
    """A PrescribedMotion (fsi.bodies.motion) that also observes the fluid:
    the Simulation calls observe() once a step with the elevation at
    gauge_x_m(), before it places the paddle.

    target               the regular waves to make (its reference point is the paddle's face at rest)
    gauge_offset_m       m, how far in front of the face the elevation is read
    calibration_periods  periods after the target's ramp over which the paddle fits its own
                         transfer function; nothing reflected may reach the gauge before they end
    drift_time_s         s, the time constant that draws the correction back (default 10 periods)
    still_level_m        m, the still water's z (default: the reference point's z + the target's depth)

    Time-varying (checkpoint() / restore()): correction_m [m] and
    correction_velocity_m_s [m/s], the paddle's extra displacement and
    velocity; history, (time [s], incoming elevation [m]) over the last
    gauge-to-face travel time; fit_sums, the calibration's normal equations
    (12 numbers); response (alpha [s], beta [s]) once calibrated."""

    target: PistonRegularWaves
    gauge_offset_m: float
    calibration_periods: float = 2.0
    drift_time_s: float | None = None
    still_level_m: float | None = None
    correction_m: float = 0.0
    correction_velocity_m_s: float = 0.0
    history: list = field(default_factory=list)
    fit_sums: list = field(default_factory=lambda: [0.0] * 12)
    response: tuple | None = None

    def __post_init__(self):
        if not (math.isfinite(self.gauge_offset_m) and self.gauge_offset_m > 0):
            raise ConfigError(f"an absorbing piston reads the water in front of it: gauge_offset_m must be > 0, "
                              f"got {self.gauge_offset_m!r}")
        if not (math.isfinite(self.calibration_periods) and self.calibration_periods >= 1.0):
            raise ConfigError(f"an absorbing piston fits its transfer function over at least one period: "
                              f"calibration_periods must be >= 1, got {self.calibration_periods!r}")
        if self.drift_time_s is not None and not self.drift_time_s > 0:
            raise ConfigError(f"drift_time_s must be positive, got {self.drift_time_s!r}")

    @property
    def reference_point_m(self):
        return self.target.reference_point_m

    @property
    def omega_rad_s(self) -> float:
        return 2 * math.pi / self.target.period_s

    @property
    def calibration_s(self) -> tuple[float, float]:
        """(start, end) [s] of the fit: the periods after the target's ramp."""
        ramp = self.target.ramp_s if self.target.ramp_s is not None else 2 * self.target.period_s
        return ramp, ramp + self.calibration_periods * self.target.period_s

    @property
    def gain_per_s(self) -> float:
        """G [1/s]: the paddle velocity per metre of elevation to absorb; 0
        until the paddle has measured its transfer function."""
        if self.response is None:
            return 0.0
        return 1.0 / math.hypot(*self.response)

    @property
    def linear_gain_per_s(self) -> float:
        """omega S / H [1/s], linear theory's G (the calibration's check)."""
        return self.omega_rad_s * self.target.stroke_m / self.target.wave_height_m

    @property
    def travel_s(self) -> float:
        """k x0 / omega [s]: a wave's phase time from the face to the gauge."""
        return self.target.wave_number_m * self.gauge_offset_m / self.omega_rad_s

    def _basis(self, time_s: float) -> tuple[float, float]:
        """(u [m/s], omega X [m/s]) of the target motion at time_s."""
        state = self.target.state(time_s)
        displacement = float(state.position_m[0]) - float(self.target.reference_point_m[0])
        return float(state.linear_velocity_m_s[0]), self.omega_rad_s * displacement

    def gauge_x_m(self, time_s: float) -> float:
        return float(self.target.state(time_s).position_m[0]) + self.correction_m + self.gauge_offset_m

    def level_m(self) -> float:
        if self.still_level_m is not None:
            return self.still_level_m
        return float(self.target.reference_point_m[2]) + self.target.depth_m

    def observe(self, elevation_m: float, time_s: float, dt: float) -> None:
        """elevation_m: the surface's height above still water at gauge_x_m()
        [m], with the paddle where state() put it; advances the correction
        over dt to time_s."""
        drift = self.drift_time_s if self.drift_time_s is not None else 10 * self.target.period_s
        start, end = self.calibration_s
        if self.response is None:
            if start <= time_s <= end and np.isfinite(elevation_m):
                self._accumulate(elevation_m, time_s, dt)
            elif time_s > end:
                self.response = self._solve()
        incoming = 0.0
        if self.response is not None and np.isfinite(elevation_m):
            incoming = (elevation_m - self.own_elevation_m(time_s)) / self.standing_factor
        self.history.append((time_s, incoming))
        arrived = time_s - self.travel_s               # the phase the outgoing wave at the gauge left the face with
        while len(self.history) > 2 and self.history[1][0] <= arrived:
            self.history.pop(0)
        (t0, r0), (t1, r1) = (self.history[0], self.history[1]) if len(self.history) > 1 else (self.history[0],) * 2
        delayed = r0 if t1 <= t0 or arrived <= t0 else r0 + (r1 - r0) * min((arrived - t0) / (t1 - t0), 1.0)
        if arrived < t0:
            delayed = 0.0                               # nothing has come back yet
        restoring = self.correction_m / drift
        if self.response is None:
            self.correction_velocity_m_s = -restoring
        else:
            alpha, beta = self.response
            self.correction_velocity_m_s = -(delayed + beta * self.omega_rad_s * self.correction_m) / alpha - restoring
        self.correction_m += self.correction_velocity_m_s * dt

    @property
    def standing_factor(self) -> float:
        """2 cos(k x0): a wave coming in and its reflection from a fixed
        paddle, at the gauge, over the incoming amplitude."""
        return 2.0 * math.cos(self.target.wave_number_m * self.gauge_offset_m)

    def own_elevation_m(self, time_s: float) -> float:
        """The elevation [m] the paddle's whole motion (target and correction)
        makes at its gauge, by the measured transfer function."""
        alpha, beta = self.response
        velocity, quadrature = self._basis(time_s)
        return (alpha * (velocity + self.correction_velocity_m_s)
                + beta * (quadrature + self.omega_rad_s * self.correction_m))

    def _accumulate(self, elevation_m: float, time_s: float, dt: float) -> None:
        row = np.array([*self._basis(time_s), 1.0])
        sums = np.asarray(self.fit_sums)
        sums[:9] += dt * np.outer(row, row).ravel()
        sums[9:] += dt * elevation_m * row
        self.fit_sums = sums.tolist()

    def _solve(self) -> tuple[float, float]:
        sums = np.asarray(self.fit_sums)
        matrix, right = sums[:9].reshape(3, 3), sums[9:]
        if not np.linalg.matrix_rank(matrix) == 3:
            raise ConfigError("an absorbing piston read no water over its calibration periods: its gauge "
                              f"{self.gauge_offset_m} m in front of the face stands outside the fluid")
        alpha, beta, _ = np.linalg.solve(matrix, right)
        if not alpha > 0.0:
            raise ConfigError(f"an absorbing piston measured an elevation at its gauge that does not rise as it "
                              f"pushes (alpha = {alpha:.3g} s): is the gauge {self.gauge_offset_m} m in front of "
                              "its face, in the water it moves?")
        # beta omega / alpha is a restoring rate of the correction's displacement (a wave at the gauge lags
        # the face's velocity); a lead would make it grow, so none is taken
        return float(alpha), float(max(beta, 0.0))

    def reset(self) -> None:
        self.correction_m = self.correction_velocity_m_s = 0.0
        self.history, self.fit_sums, self.response = [], [0.0] * 12, None

    def checkpoint(self) -> dict:
        """The time-varying values, as JSON takes them."""
        return {"correction_m": self.correction_m, "correction_velocity_m_s": self.correction_velocity_m_s,
                "history": [list(row) for row in self.history], "fit_sums": list(self.fit_sums),
                "response": None if self.response is None else list(self.response)}

    def restore(self, values: dict) -> None:
        self.correction_m, self.correction_velocity_m_s = values["correction_m"], values["correction_velocity_m_s"]
        self.history = [tuple(row) for row in values["history"]]
        self.fit_sums = list(values["fit_sums"])
        self.response = None if values["response"] is None else tuple(values["response"])

    def state(self, time_s: float) -> BodyState:
        target = self.target.state(time_s)
        return BodyState(position_m=target.position_m + np.array([self.correction_m, 0.0, 0.0]),
                         linear_velocity_m_s=target.linear_velocity_m_s
                         + np.array([self.correction_velocity_m_s, 0.0, 0.0]))
