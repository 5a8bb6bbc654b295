"""Active wave absorption at a piston paddle: the paddle corrects its motion
from the surface elevation at its face, so that a wave coming back to it
(reflected by a structure or the flume's end) leaves through it instead of
being reflected again (Schäffer & Klopman 2000, "Review of multidirectional
active wave absorption methods", J. Waterway, Port, Coastal, Ocean Eng.
126(2):88-97, Sec. 2; the AWAS of Altomare et al. 2017 in DualSPHysics is
the shallow-water form of the same feedback).

The paddle is made to generate the target waves; the elevation it then
reads at its face is the target's, eta_target = (H/S) u_target / omega (a
piston's far field is in phase with its velocity, Biesel's height-to-stroke
ratio H/S), plus what came back, eta_r. To send out a wave that cancels
eta_r it moves with the extra velocity

    u_c = -G eta_r,   G = omega S / H

G inverts the transfer function at the design frequency (in shallow water
it tends to sqrt(g / d), the AWAS gain). The elevation is read at a gauge
x0 in front of the face, far enough that the paddle's evanescent modes have
died out (they decay as exp(-pi x / d): x0 = d leaves 4 %): the target there
is the face's delayed by k x0 / omega, and what came back reaches the face
k x0 / omega after it passed the gauge, so the paddle answers the gauge's
reading of that long ago (a causal delay, kept as a short history). The
correction's displacement is drawn back to zero over drift_time_s so that
the paddle does not creep.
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

    target           the regular waves to make (its reference point is the paddle's face at rest)
    gauge_offset_m   m, how far in front of the face the elevation is read (about the depth)
    drift_time_s     s, the time constant that draws the correction back (default 10 periods)
    still_level_m    m, the still water's z (default: the reference point's z + the target's depth)

    Time-varying (kept in checkpoints): correction_m [m], correction_velocity_m_s [m/s]."""

    target: PistonRegularWaves
    gauge_offset_m: float
    drift_time_s: float | None = None
    still_level_m: float | None = None
    correction_m: float = 0.0
    correction_velocity_m_s: float = 0.0
    #: (time [s], returned elevation at the gauge [m]) over the last travel time, oldest first
    history: list = field(default_factory=list)

    def __post_init__(self):
        if not (math.isfinite(self.gauge_offset_m) and self.gauge_offset_m > 0):
            raise ConfigError(f"an absorbing piston reads the water in front of it: gauge_offset_m must be > 0, "
                              f"got {self.gauge_offset_m!r}")
        if self.drift_time_s is not None and not self.drift_time_s > 0:
            raise ConfigError(f"drift_time_s must be positive, got {self.drift_time_s!r}")

    @property
    def reference_point_m(self):
        return self.target.reference_point_m

    @property
    def gain_per_s(self) -> float:
        """G [1/s]: the paddle velocity per metre of elevation to absorb."""
        return 2 * math.pi / self.target.period_s * self.target.stroke_m / self.target.wave_height_m

    def _target_velocity(self, time_s: float) -> float:
        return float(self.target.state(time_s).linear_velocity_m_s[0])

    @property
    def travel_s(self) -> float:
        """k x0 / omega [s]: a wave's phase time from the face to the gauge."""
        return self.target.wave_number_m * self.gauge_offset_m * self.target.period_s / (2 * math.pi)

    def target_elevation_m(self, time_s: float) -> float:
        """The elevation [m] the target motion alone makes at the gauge."""
        omega = 2 * math.pi / self.target.period_s
        face_time = max(time_s - self.travel_s, 0.0)
        return self.target.wave_height_m / self.target.stroke_m * self._target_velocity(face_time) / omega

    def gauge_x_m(self, time_s: float) -> float:
        return float(self.target.state(time_s).position_m[0]) + self.correction_m + self.gauge_offset_m

    def level_m(self) -> float:
        if self.still_level_m is not None:
            return self.still_level_m
        return float(self.target.reference_point_m[2]) + self.target.depth_m

    def observe(self, elevation_m: float, time_s: float, dt: float) -> None:
        """elevation_m: the surface's height above still water at gauge_x_m()
        [m]; advances the correction over dt to time_s."""
        drift = self.drift_time_s if self.drift_time_s is not None else 10 * self.target.period_s
        returned = elevation_m - self.target_elevation_m(time_s) if np.isfinite(elevation_m) else 0.0
        self.history.append((time_s, returned))
        arrived = time_s - self.travel_s               # what passed the gauge then is at the face now
        while len(self.history) > 2 and self.history[1][0] <= arrived:
            self.history.pop(0)
        (t0, r0), (t1, r1) = (self.history[0], self.history[1]) if len(self.history) > 1 else (self.history[0],) * 2
        at_face = r0 if t1 <= t0 or arrived <= t0 else r0 + (r1 - r0) * min((arrived - t0) / (t1 - t0), 1.0)
        if arrived < t0:
            at_face = 0.0                               # nothing has come back yet
        self.correction_velocity_m_s = -self.gain_per_s * at_face - self.correction_m / drift
        self.correction_m += self.correction_velocity_m_s * dt

    def reset(self) -> None:
        self.correction_m = self.correction_velocity_m_s = 0.0
        self.history = []

    def state(self, time_s: float) -> BodyState:
        target = self.target.state(time_s)
        return BodyState(position_m=target.position_m + np.array([self.correction_m, 0.0, 0.0]),
                         linear_velocity_m_s=target.linear_velocity_m_s
                         + np.array([self.correction_velocity_m_s, 0.0, 0.0]))
