"""Still water of depth H in a closed-bottom open tank (2D or 3D).

After the start-up transient the pressure must be hydrostatic:
pressure_error = RMS(p - rho0 g (H - z)) / (rho0 g H) over fluid particles at
least 2h from any wall, averaged over the samples of the last
`judge_window_s`; leaked = fluid particles outside the container plus any
removed from the domain. p is each particle's EOS pressure (gauge, 0 at
the free surface), as PySPH and DualSPHysics report it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.config import dam_break_sound_speed
from fsi.sph.terms.eos import pressure
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import Recorder, ValidationCase, case_parameters


@dataclass(frozen=True)
class HydrostaticConfig:
    dim: int = 2
    depth_m: float = 1.0               # H
    tank_width_m: float = 1.0          # x (and y in 3D)
    freeboard_m: float = 0.2           # wall height above the water
    viscosity_alpha: float = 0.1
    gravity_m_s2: float = 9.81
    end_time_s: float = 5.0
    judge_window_s: float = 1.0


class Hydrostatic(ValidationCase):
    description = "still-water tank: hydrostatic pressure and no leakage through DBC walls"

    def __init__(self, config: HydrostaticConfig = HydrostaticConfig(), **scheme):
        self.config = config
        self.scheme = scheme
        self.dim = config.dim
        self.name = f"hydrostatic{config.dim}d"

    def default_dp(self) -> float:
        # 3D: H/10 leaves a standing acoustic oscillation (pressure_error 0.038
        # after 5 s); H/15 is the coarsest tried that meets 0.02 (0.017)
        return self.config.depth_m / (40 if self.dim == 2 else 15)

    def build(self, dp: float) -> Case:
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=c.dim, particle_spacing_m=dp,
            # no flow is expected; the dam-break speed of the same depth
            # bounds any sloshing the start could cause
            sound_speed_m_s=dam_break_sound_speed(c.depth_m, c.gravity_m_s2),
            artificial_viscosity_alpha=c.viscosity_alpha,
            gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
        width_y = c.tank_width_m if c.dim == 3 else 0.0
        builder = CaseBuilder(parameters)
        builder.add_fluid_block((0, 0, 0), (c.tank_width_m, width_y, c.depth_m))
        builder.add_tank((0, 0, 0), (c.tank_width_m, width_y, c.depth_m + c.freeboard_m))
        return builder.build(self.name)

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def _interior(self, position, h, width):
        inside = (position[:, 0] > 2 * h) & (position[:, 0] < width - 2 * h) & (position[:, 2] > 2 * h)
        if self.config.dim == 3:
            inside &= (position[:, 1] > 2 * h) & (position[:, 1] < width - 2 * h)
        return inside

    def _leaked(self, position, width):
        outside = (position[:, 0] < 0) | (position[:, 0] > width) | (position[:, 2] < 0)
        if self.config.dim == 3:
            outside |= (position[:, 1] < 0) | (position[:, 1] > width)
        return int(outside.sum())

    def recorder(self, case: Case) -> Recorder:
        p = case.parameters
        c = self.config
        # the water as filled: at a dp that does not divide the tank, the particles that fit
        # (fsi.build.boxes), and the exact pressure is that of the water the run holds
        width, _, depth = (float(size) for size in case.fluid_blocks[0].extent_m())
        rho_g_h = p.reference_density_kg_m3 * c.gravity_m_s2 * depth

        def measure(simulation):
            state = simulation.state
            fluid = state.fluid
            position = state.position[fluid]
            p_sim = pressure(state.density[fluid], p.reference_density_kg_m3, p.tait_b_pa, p.eos_gamma)
            p_exact = p.reference_density_kg_m3 * c.gravity_m_s2 * (depth - position[:, 2])
            interior = self._interior(position, p.smoothing_length_m, width)
            error = math.sqrt(float(np.mean((p_sim[interior] - p_exact[interior]) ** 2))) / rho_g_h
            bottom = interior & (position[:, 2] < 4 * p.particle_spacing_m)
            return {"pressure_error": error,
                    "bottom_pressure_ratio": float(np.mean(p_sim[bottom] / p_exact[bottom])) if bottom.any() else 0.0,
                    "leaked": self._leaked(position, width) + simulation.removed_fluid,
                    "max_speed_m_s": float(np.sqrt((state.velocity[fluid] ** 2).sum(axis=1)).max())}

        return Recorder(measure, interval_s=0.05)

    def judge(self, record: RunRecord) -> Verdict:
        case, recorder, summary = record.case, record.recorder, record.summary
        t = recorder.column("time_s")
        window = t >= t[-1] - self.config.judge_window_s
        metrics = {"pressure_error": float(np.mean(recorder.column("pressure_error")[window])),
                   "leaked": int(recorder.column("leaked")[-1]),
                   "max_speed_m_s": float(recorder.column("max_speed_m_s")[window].max())}
        reference = {"pressure_error": "<= 0.02 of rho0 g H (analytic p = rho0 g (H - z))", "leaked": "0"}
        passed = metrics["pressure_error"] <= 0.02 and metrics["leaked"] == 0 and summary.sim_time_s >= 5.0 - 1e-9
        return Verdict(metrics, reference, passed)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        figure, axis = plt.subplots(figsize=(6, 4))
        axis.semilogy(recorder.column("time_s"), recorder.column("pressure_error"))
        axis.axhline(0.02, color="k", ls="--", label="acceptance 0.02")
        axis.set(xlabel="t [s]", ylabel="RMS(p - p_hydrostatic) / (rho0 g H)", title=self.name)
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)


def hydrostatic2d(**scheme) -> Hydrostatic:
    """The 2D tank at rest (registered as hydrostatic2d)."""
    return Hydrostatic(HydrostaticConfig(dim=2), **scheme)


def hydrostatic3d(**scheme) -> Hydrostatic:
    """The 3D tank at rest, run for 5 s (registered as hydrostatic3d)."""
    return Hydrostatic(HydrostaticConfig(dim=3, end_time_s=5.0), **scheme)
