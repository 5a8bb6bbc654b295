"""A channel fed through an inlet and drained through an outlet
(fsi.sph.open_boundary, after Tafuni et al. 2018, whose Sec. 5.1 runs the
same test): water of depth h flows at U over a flat free-slip floor, the
inlet imposing U and h, the outlet holding the level h (a subcritical
channel is controlled from downstream: an outlet that reads its level from
the fluid lets it drain, Froude number here U / sqrt(g h) = 0.30).

The channel starts filled to h and moving at U, the uniform state, and runs
for 10 flow-through times L / U; over the last 5 the open boundaries must hold
it:

depth_error          |mean level - h| / h, the level the top of the fluid at
                     three gauges (L/4, L/2, 3L/4: the highest particle
                     within dp of the gauge, plus dp/2)
velocity_error       |mean u - U| / U, u the mean over the fluid in the middle
                     half of the channel (particles of equal volume: the
                     depth-averaged velocity)
mass_balance_error   |mass in - mass out - change of fluid mass - mass the
                     guards removed| / mass in, over the window
discharge_error      |inflow rate - rho0 U h| / (rho0 U h), reported

The floor is mDBC with free slip, the kernel Wendland's and the Shepard
filter off (as DualSPHysics runs mDBC). Measured at dp = 0.01 m, each in a
periodic channel without open boundaries too, so a wall matter and not the
boundaries': with DBC the floor's gap lifts the water by about dp/2 and its
artificial viscosity brakes the flow (level 0.109 m, u 0.22 m/s after 6 s);
with mDBC and the Shepard filter every 30 steps the bottom row sinks into
the floor, after 0.6 s of flow with the cubic spline and 2.5 s with
Wendland's; with the filter off it stays at dp/2 above the floor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.build.open_boundaries import thinnest_buffer_m
from fsi.run.boundary_flow import ledger_row
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import Recorder, ValidationCase, case_parameters

TOLERANCES = {"depth_error": 0.02, "velocity_error": 0.02, "mass_balance_error": 0.01}


@dataclass(frozen=True)
class OpenChannelConfig:
    depth_m: float = 0.1                 # h
    velocity_m_s: float = 0.3            # U
    length_m: float = 0.6                # L, from the inlet's plane to the outlet's
    flow_throughs: float = 10.0          # run length in L / U
    judged_flow_throughs: float = 5.0    # the window: the last ones
    particles_in_depth: int = 10         # h / dp
    #: c0 over sqrt(g h), Mach number U / c0 = 0.015. At 10 (the usual c0 = 10 u_max) the column
    #: settles 2.2 % low and runs 2.5 % fast over the window (dp = 0.01 m); at 20, 1.3 % and 1.3 %
    sound_speed_over_wave_speed: float = 20.0

    @property
    def flow_through_s(self) -> float:
        return self.length_m / self.velocity_m_s


def channel_case(name: str, parameters, length_m: float, depth_m: float, velocity_m_s: float,
                 inlet_velocity_m_s, inlet_depth_m, outlet_depth_m, outlet_non_reflecting=None) -> Case:
    """A 2D channel from x = 0 to length_m over a floor at z = 0, filled to
    depth_m and moving at velocity_m_s; an inlet at x < 0 and an outlet past
    length_m, each a whole number of dp at least a kernel support thick and
    twice depth_m high (room for a rising level). The velocity and depths
    are as add_inlet and add_outlet take them."""
    dp = parameters.particle_spacing_m
    buffer = thinnest_buffer_m(parameters)
    floor = parameters.wall_layers * dp
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0.0, 0.0, 0.0), (length_m, 0.0, depth_m))
    # the floor runs a support past both buffers, so that their bottom rows see a full floor
    builder.add_boundary_block((-2 * buffer, 0.0, -floor), (length_m + 2 * buffer, 0.0, 0.0))
    builder.add_inlet((-buffer, 0.0, 0.0), (0.0, 0.0, 2 * depth_m), "+x", velocity_m_s=inlet_velocity_m_s,
                      depth_m=inlet_depth_m)
    builder.add_outlet((length_m, 0.0, 0.0), (length_m + buffer, 0.0, 2 * depth_m), "+x", depth_m=outlet_depth_m,
                       non_reflecting=outlet_non_reflecting)
    case = builder.build(name)
    state = case.state
    state.velocity[state.fluid, 0] = velocity_m_s           # the uniform state
    state.velocity_previous[:] = state.velocity
    return case


class OpenChannel2D(ValidationCase):
    name = "open_channel2d"
    dims = (2,)
    description = "uniform flow through an inlet and an outlet (Tafuni et al. 2018): depth, velocity, mass balance"
    SCHEME_DEFAULTS = {"wall_treatment": "mdbc", "mdbc_slip": "free_slip", "kernel": "wendland",
                       "shepard_every_steps": 0}

    def __init__(self, config: OpenChannelConfig = OpenChannelConfig(), **scheme):
        self.config = config
        self.scheme = {**self.SCHEME_DEFAULTS, **scheme}

    def default_dp(self) -> float:
        return self.config.depth_m / self.config.particles_in_depth

    def end_time_s(self) -> float:
        return self.config.flow_throughs * self.config.flow_through_s

    def build(self, dp: float) -> Case:
        c = self.config
        parameters = case_parameters(self.scheme, dim=2, particle_spacing_m=dp,
                                     sound_speed_m_s=c.sound_speed_over_wave_speed * math.sqrt(9.81 * c.depth_m))
        return channel_case(self.name, parameters, c.length_m, c.depth_m, c.velocity_m_s,
                            inlet_velocity_m_s=c.velocity_m_s, inlet_depth_m=c.depth_m, outlet_depth_m=c.depth_m)

    def gauges_m(self) -> np.ndarray:
        return self.config.length_m * np.array([0.25, 0.5, 0.75])

    def recorder(self, case: Case) -> Recorder:
        c, dp = self.config, case.parameters.particle_spacing_m
        gauges = self.gauges_m()

        def measure(simulation):
            state = simulation.state
            fluid = state.fluid
            x, z = state.position[fluid, 0], state.position[fluid, 2]
            levels = [float(z[np.abs(x - g) <= dp].max()) + 0.5 * dp if np.any(np.abs(x - g) <= dp) else 0.0
                      for g in gauges]
            middle = (x >= 0.25 * c.length_m) & (x <= 0.75 * c.length_m)
            return {"level_m": float(np.mean(levels)), "level_spread_m": float(np.ptp(levels)),
                    "velocity_m_s": float(state.velocity[fluid][middle, 0].mean()), **ledger_row(simulation)}

        return Recorder(measure, interval_s=0.05)

    def judge(self, record: RunRecord) -> Verdict:
        c, recorder, summary = self.config, record.recorder, record.summary
        t = recorder.column("time_s")
        window = t >= t[-1] - c.judged_flow_throughs * c.flow_through_s - 1e-9
        first, last = np.flatnonzero(window)[[0, -1]]
        column = recorder.column
        mass_in = column("mass_in_kg")[last] - column("mass_in_kg")[first]
        mass_out = column("mass_out_kg")[last] - column("mass_out_kg")[first]
        change = column("fluid_mass_kg")[last] - column("fluid_mass_kg")[first]
        lost = column("lost_mass_kg")[last] - column("lost_mass_kg")[first]
        rho0 = record.case.parameters.reference_density_kg_m3
        expected_rate = rho0 * c.velocity_m_s * c.depth_m
        level = column("level_m")[window]
        velocity = column("velocity_m_s")[window]
        metrics = {"depth_error": abs(float(level.mean()) - c.depth_m) / c.depth_m,
                   "velocity_error": abs(float(velocity.mean()) - c.velocity_m_s) / c.velocity_m_s,
                   "mass_balance_error": abs(mass_in - mass_out - change - lost) / max(mass_in, 1e-300),
                   "discharge_error": abs(mass_in / (t[last] - t[first]) - expected_rate) / expected_rate,
                   "depth_range_m": [float(level.min()), float(level.max())],
                   "velocity_range_m_s": [float(velocity.min()), float(velocity.max())],
                   "lost_fluid": int(summary.removed_fluid + summary.excluded_fluid)}
        reference = {name: f"<= {tolerance}" for name, tolerance in TOLERANCES.items()}
        reference.update(depth_error=f"<= 0.02 (against h = {c.depth_m} m)",
                         velocity_error=f"<= 0.02 (against U = {c.velocity_m_s} m/s)", lost_fluid="0")
        passed = (all(metrics[name] <= tolerance for name, tolerance in TOLERANCES.items())
                  and metrics["lost_fluid"] == 0 and summary.sim_time_s >= self.end_time_s() - 1e-9)
        return Verdict(metrics, reference, passed)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        c = self.config
        t = recorder.column("time_s") / c.flow_through_s
        figure, (depth, velocity) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        depth.plot(t, recorder.column("level_m") / c.depth_m, label="mean of three gauges")
        velocity.plot(t, recorder.column("velocity_m_s") / c.velocity_m_s, label="middle half")
        for axis, name in ((depth, "level / h"), (velocity, "u / U")):
            axis.axhline(1.0, color="k", lw=0.8)
            for bound in (0.98, 1.02):
                axis.axhline(bound, color="k", ls="--", lw=0.6)
            axis.axvspan(c.flow_throughs - c.judged_flow_throughs, c.flow_throughs, color="0.9")
            axis.set(ylabel=name)
            axis.grid(alpha=0.3)
            axis.legend()
        velocity.set(xlabel="t U / L (judged: shaded)")
        depth.set(title=self.name)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
