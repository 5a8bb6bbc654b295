"""Greenhow & Lin (1983): a free 2D circular cylinder, D = 0.11 m, entering
still water at 2.955 m/s, for body densities 500 and 1000 kg/m^3.

depth_error = RMS(pen_sim - pen_exp) over the experiment's samples, in
units of D, for each density; the case's metric is the worse of the two.
pen = (y0 - y) / D, the centre's penetration since water contact, against
t* = t sqrt(g / D) from contact.

Set-up (from the data's headers): water depth 0.3 m, tank 1.0 m wide; the
cylinder starts touching the free surface, moving down at the entry speed,
free in the plane.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.build.geometry import cylinder_prism
from fsi.system import RunSummary
from fsi.run.scene import RunRecord, Verdict
from fsi.run.runner import RunResult
from fsi.validation.common import PartRun, Recorder, ValidationCase, case_parameters, reference_table


@dataclass(frozen=True)
class CylinderEntryConfig:
    diameter_m: float = 0.11
    entry_speed_m_s: float = 2.955
    water_depth_m: float = 0.3
    tank_width_m: float = 1.0
    densities_kg_m3: tuple[float, ...] = (500.0, 1000.0)
    viscosity_alpha: float = 0.1
    gravity_m_s2: float = 9.81
    end_time_star: float = 1.9           # t sqrt(g/D), past the last sample of either density


DATA = {500.0: "cylinder_entry_greenhow_lin_rho500_exp.csv", 1000.0: "cylinder_entry_greenhow_lin_rho1000_exp.csv"}


class CylinderEntry(ValidationCase):
    name = "cylinder_entry"
    dim = 2
    description = "Greenhow & Lin (1983) free 2D cylinder entering water, densities 500 and 1000 kg/m^3"
    not_one_run = ("cylinder_entry is two runs, one per body density (500 and 1000 kg/m^3), each judged "
                   "against its own experiment, not one run: fsi validate cylinder_entry runs both")
    reported_only = ("the 1000 kg/m^3 run: its samples are not a body's motion (they sink 1.73 x faster than "
                     "free fall from the entry speed allows); the 500 kg/m^3 run is an acceptance test")

    def __init__(self, config: CylinderEntryConfig = CylinderEntryConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        return self.config.diameter_m / 30

    def build_for(self, dp: float, density: float) -> Case:
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp,
            # 10 x the fastest expected speed: the entry speed
            sound_speed_m_s=10 * max(c.entry_speed_m_s, math.sqrt(2 * c.gravity_m_s2 * c.water_depth_m)),
            artificial_viscosity_alpha=c.viscosity_alpha,
            gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
        builder = CaseBuilder(parameters)
        width = round(c.tank_width_m / dp) * dp
        depth = round(c.water_depth_m / dp) * dp
        builder.add_fluid_block((0, 0, 0), (width, 0, depth))
        builder.add_tank((0, 0, 0), (width, 0, depth + 2 * c.diameter_m))
        centre = (0.5 * width, 0.0, depth + 0.5 * c.diameter_m)
        builder.add_body("cylinder", cylinder_prism(c.diameter_m, centre), density_kg_m3=density,
                         velocity_m_s=(0.0, 0.0, -c.entry_speed_m_s))
        return builder.build(f"{self.name}_rho{density:g}")

    def build(self, dp: float) -> Case:
        return self.build_for(dp, self.config.densities_kg_m3[0])

    def end_time_s(self) -> float:
        return self.config.end_time_star * math.sqrt(self.config.diameter_m / self.config.gravity_m_s2)

    def recorder(self, case: Case) -> Recorder:
        start = case.bodies[0].initial_state.position_m[2]

        def measure(simulation):
            body = simulation.coupling.states[0]
            return {"penetration": float((start - body.position_m[2]) / self.config.diameter_m),
                    "velocity_z_m_s": float(body.linear_velocity_m_s[2])}
        return Recorder(measure, interval_s=0.001)

    def run(self, dp=None, end_time_s=None, progress=False, plot_path=None, adapter=None) -> RunResult:
        """One run per density; the result combines them."""
        dp = dp if dp is not None else self.default_dp()
        runs = {}
        for density in self.config.densities_kg_m3:
            sub = PartRun(f"{self.name}_rho{density:g}", 2, lambda dp, d=density: self.build_for(dp, d),
                          self.end_time_s(), self.recorder, lambda record, d=density: self.judge_density(d, record))
            runs[density] = (sub, sub.run(dp=dp, end_time_s=end_time_s, progress=progress, adapter=adapter))
        errors = {f"depth_error_rho{d:g}": r.metrics["depth_error"] for d, (_, r) in runs.items()}
        data_checks = {f"data_speed_over_free_fall_rho{d:g}": self.data_speed_over_free_fall(d) for d in runs}
        worst = max(errors.values(), key=lambda e: e if math.isfinite(e) else math.inf)
        results = [r for _, r in runs.values()]
        if plot_path is not None:
            self._plot(runs, Path(plot_path), dp)
        kept = ("removed_fluid", "leaked_fluid", "fluid_mass_kg", "fluid_volume_m3", "timings_s")
        return RunResult(
            name=self.name, status="; ".join(sorted({r.status for r in results})),
            particles=sum(r.particles for r in results), steps=sum(r.steps for r in results),
            sim_time_s=results[0].sim_time_s, wall_s=sum(r.wall_s for r in results), dp=dp, dim=2,
            removed_fluid=sum(r.removed_fluid for r in results), excluded_fluid=sum(r.excluded_fluid for r in results),
            leaked_fluid=sum(r.leaked_fluid for r in results),
            metrics={"depth_error": worst, **errors, **data_checks},
            reference={"depth_error": "<= 0.10 (Greenhow & Lin 1983), worst of the densities",
                       **{name: "reported only: <= 1 for any body entering water (the data's own check)"
                          for name in data_checks}},
            passed=all(r.passed for r in results) and worst <= 0.10,
            notes={d: {k: getattr(r, k) for k in kept} for d, (_, r) in runs.items()})

    def judge_density(self, density: float, record: RunRecord) -> Verdict:
        """One density's run against its experiment."""
        recorder = record.recorder
        _, data = reference_table(DATA[density])
        scale = math.sqrt(self.config.gravity_m_s2 / self.config.diameter_m)
        t_star = recorder.column("time_s") * scale
        covered = data[:, 0] <= t_star[-1] + 1e-9
        simulated = np.interp(data[covered, 0], t_star, recorder.column("penetration"))
        error = float(np.sqrt(np.mean((simulated - data[covered, 1]) ** 2))) if covered.all() else float("nan")
        return Verdict({"depth_error": error}, {}, error <= 0.10)

    def data_speed_over_free_fall(self, density: float) -> float:
        """The experiment's own check: the largest mean sinking speed between
        consecutive samples over the speed of free fall from the entry speed
        to the later one's depth, sqrt(U0^2 + 2 g pen D). No body entering
        water moves faster: the water's pressure and drag oppose its weight,
        and the water and its splash only take kinetic energy from it. Above
        1, the samples are not the motion of a body released at this entry
        speed."""
        c = self.config
        _, data = reference_table(DATA[density])
        t = data[:, 0] / math.sqrt(c.gravity_m_s2 / c.diameter_m)
        depth = data[:, 1] * c.diameter_m
        mean_speed = np.diff(depth) / np.diff(t)
        free_fall = np.sqrt(c.entry_speed_m_s ** 2 + 2 * c.gravity_m_s2 * np.maximum(depth[1:], 0.0))
        return float((mean_speed / free_fall).max())

    def _plot(self, runs, path: Path, dp: float) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        scale = math.sqrt(self.config.gravity_m_s2 / self.config.diameter_m)
        figure, axis = plt.subplots(figsize=(7, 4))
        for density, (sub, _) in runs.items():
            _, data = reference_table(DATA[density])
            line, = axis.plot(sub.last_recorder.column("time_s") * scale, sub.last_recorder.column("penetration"),
                              label=f"fsi, {density:g} kg/m^3")
            axis.plot(data[:, 0], data[:, 1], "o", color=line.get_color(), label=f"Greenhow & Lin, {density:g}")
        axis.set(xlabel="t* = t sqrt(g/D)", ylabel="penetration / D",
                 title=f"cylinder water entry, dp = D/{self.config.diameter_m / dp:.0f}")
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
