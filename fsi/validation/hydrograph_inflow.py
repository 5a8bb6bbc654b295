"""A flood hydrograph fed into a channel through an inlet
(fsi.sph.open_boundary): the CSV fsi/validation/data/hydrograph_flood.csv
(t, u, h: a synthetic lab-scale flood, 0.08 m deep at 0.25 m/s rising to
0.12 m and back over 7 s) read by fsi.sph.hydrograph and imposed at the
inlet's plane, u and h interpolated between its rows.

The flood is a simple wave of shallow-water theory (Stoker 1957, Ch. 10):
its u and h keep u - 2 sqrt(g h) at the base flow's, as a flood that has
come down a long frictionless reach does, and each depth travels downstream
at its own celerity u(h) + sqrt(g h) (1.14 m/s on the base flow, 1.73 m/s
at the peak). The depth at x is then the inlet's, h(x, t) = h_in(tau) with
t = tau + x / (u(h_in(tau)) + sqrt(g h_in(tau))), until the wave steepens
into a bore (far downstream of this 0.6 m channel: the rise takes 3 s). The
outlet is non-reflecting (add_outlet's non_reflecting: its velocity follows
the fluid's level at its plane by the characteristic that enters it,
u - 2 sqrt(g h) held at the base flow's), so that the inlet's level, not the
outlet's, sets the channel's. An outlet holding a level would control the
subcritical channel from downstream (the gauge then reads that level); one
that only extrapolates the velocity lets the level drift (8 % down in 3 s at
h / dp = 10).

level_error: the mean over the run, after the base flow's travel time over
the channel, of |level at the gauge (x = L/2, fsi.run.measurements.
SurfaceGauges) - h(L/2, t)|, over the flood's mean depth; level_max_error
the largest, over the same.
mass_balance_error as in open_channel2d.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from fsi.build.case import Case
from fsi.run.boundary_flow import ledger_row
from fsi.run.measurements import SurfaceGauges
from fsi.run.scene import RunRecord, Verdict
from fsi.sph.hydrograph import Hydrograph
from fsi.sph.neighbors import CellList
from fsi.validation.common import Recorder, ValidationCase, case_parameters
from fsi.validation.open_channel import OpenChannel2D, channel_case

LEVEL_TOLERANCE = 0.05
GRAVITY = 9.81


@dataclass(frozen=True)
class HydrographInflowConfig:
    hydrograph_file: str = "hydrograph_flood.csv"      # in fsi/validation/data
    length_m: float = 0.6
    end_time_s: float = 8.0
    particles_in_depth: int = 10                        # at the base flow
    sound_speed_over_wave_speed: float = 20.0           # c0 / sqrt(g h_max), as open_channel2d


class HydrographInflow2D(ValidationCase):
    name = "hydrograph_inflow2d"
    dims = (2,)
    description = "a CSV flood hydrograph through an inlet: the level downstream follows h(t - travel)"
    SCHEME_DEFAULTS = OpenChannel2D.SCHEME_DEFAULTS

    def __init__(self, config: HydrographInflowConfig = HydrographInflowConfig(), **scheme):
        self.config = config
        self.scheme = {**self.SCHEME_DEFAULTS, **scheme}
        self.hydrograph = Hydrograph.from_csv(Path(str(files("fsi.validation").joinpath("data",
                                                                                        config.hydrograph_file))))

    def default_dp(self) -> float:
        return self.hydrograph.depth(0.0) / self.config.particles_in_depth

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def celerity_m_s(self, depth_m=None):
        """u(h) + sqrt(g h) [m/s], the simple wave's celerity at the depth
        depth_m (default the base flow's), u(h) by the hydrograph's own
        invariant u - 2 sqrt(g h) = U0 - 2 sqrt(g h0)."""
        base_depth, base_velocity = self.hydrograph.depth(0.0), self.hydrograph.velocity(0.0)
        depth = np.asarray(base_depth if depth_m is None else depth_m, dtype=float)
        velocity = base_velocity + 2.0 * (np.sqrt(GRAVITY * depth) - math.sqrt(GRAVITY * base_depth))
        return velocity + np.sqrt(GRAVITY * depth)

    def build(self, dp: float) -> Case:
        c, flood = self.config, self.hydrograph
        parameters = case_parameters(self.scheme, dim=2, particle_spacing_m=dp,
                                     sound_speed_m_s=c.sound_speed_over_wave_speed
                                     * math.sqrt(GRAVITY * max(flood.depth_m)))
        return channel_case(self.name, parameters, c.length_m, flood.depth(0.0), flood.velocity(0.0),
                            inlet_velocity_m_s=flood, inlet_depth_m=flood, outlet_depth_m=None,
                            outlet_non_reflecting=(flood.velocity(0.0), flood.depth(0.0)))

    def recorder(self, case: Case) -> Recorder:
        c, top = self.config, 2.0 * max(self.hydrograph.depth_m)
        gauge = SurfaceGauges.wave_gauge("middle", 0.5 * c.length_m, 0.0, top)

        def measure(simulation):
            cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m)
            return {"level_m": float(gauge.sample(simulation, cells)["depth_m"][0]), **ledger_row(simulation)}

        return Recorder(measure, interval_s=0.05)

    def expected_level_m(self, t: np.ndarray, x_m: float | None = None) -> np.ndarray:
        """h(x, t) of the simple wave at x_m (default the gauge's, L/2):
        each inlet depth h_in(tau) arrives at tau + x / celerity(h_in(tau))."""
        x = 0.5 * self.config.length_m if x_m is None else x_m
        tau = np.linspace(-1.0, float(np.max(t)), 4001)
        depth = np.interp(tau, self.hydrograph.time_s, self.hydrograph.depth_m)
        arrival = tau + x / self.celerity_m_s(depth)
        return np.interp(t, arrival, depth)      # arrival increases: no bore before x

    def judge(self, record: RunRecord) -> Verdict:
        recorder, summary = record.recorder, record.summary
        t = recorder.column("time_s")
        # after the first travel time (a run cut shorter than that: its last sample)
        judged = t >= min(self.config.length_m / self.celerity_m_s(), t[-1])
        level = recorder.column("level_m")[judged]
        expected = self.expected_level_m(t[judged])
        scale = float(np.mean(self.hydrograph.depth_m))
        column = recorder.column
        mass_in = column("mass_in_kg")[-1]
        unaccounted = (column("fluid_mass_kg")[0] + mass_in - column("mass_out_kg")[-1] - column("lost_mass_kg")[-1]
                       - column("fluid_mass_kg")[-1])
        metrics = {"level_error": float(np.mean(np.abs(level - expected))) / scale,
                   "level_max_error": float(np.max(np.abs(level - expected))) / scale,
                   "mass_balance_error": abs(float(unaccounted)) / max(float(mass_in), 1e-300),
                   "lost_fluid": int(summary.removed_fluid + summary.excluded_fluid)}
        reference = {"level_error": f"<= {LEVEL_TOLERANCE} (mean |level - h(t - travel)| / mean h)",
                     "mass_balance_error": "<= 0.01", "lost_fluid": "0"}
        passed = (metrics["level_error"] <= LEVEL_TOLERANCE and metrics["mass_balance_error"] <= 0.01
                  and metrics["lost_fluid"] == 0 and summary.sim_time_s >= self.end_time_s() - 1e-9)
        return Verdict(metrics, reference, passed)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        t = recorder.column("time_s")
        figure, axis = plt.subplots(figsize=(8, 4))
        axis.plot(self.hydrograph.time_s, self.hydrograph.depth_m, "k:", label="inlet h(t)")
        axis.plot(t, self.expected_level_m(t), "k-", label="simple wave at the gauge")
        axis.plot(t, recorder.column("level_m"), ".", ms=3, label="fsi, gauge at L/2")
        axis.set(xlabel="t [s]", ylabel="depth [m]", title=self.name)
        axis.grid(alpha=0.3)
        axis.legend()
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
