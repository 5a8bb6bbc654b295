"""The same scenes on both rigid-body backends: a validation of each against
the other (fsi validate adapter_swap).

Scene 1, no contact: the floating_box2d box, free in the plane (x, z,
rotation about y), released at 0.4 of its height in still water.
Scene 2, contact: a 2D dam break (0.4 m column) pushes two car-like boxes
(0.12 x 0.06 m, 600 kg/m^3, standing in its path) into each other and
against the far wall.

swap_position_diff          max over bodies and time of |R_builtin - R_pybullet| / body size, scene 1
swap_position_diff_contact  the same for scene 2
swap_angle_diff_deg         max over bodies, time and scenes of the angle between their orientations
swap_agree_until_s_contact  scene 2: the last time up to which every body on both backends stays
                            within 0.05 of its size of the other (where contact chaos begins)
Both backends receive the same kind of SPH wrench; they differ in their
integrators (built-in: velocity Verlet with an exact free rotation;
PyBullet: semi-implicit Euler) and, in scene 2, in their contact models
(built-in penalty springs on fcl hulls; Bullet's impulse solver).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fsi.bodies.types import DegreesOfFreedom
from fsi.build.case import Case, CaseBuilder
from fsi.config import GuardLimits, dam_break_sound_speed
from fsi.build.geometry import box_prism
from fsi.bodies.rotation import angle_between
from fsi.run.runner import RunResult, run_scene
from fsi.run.scene import Scene
from fsi.validation.common import Recorder, ValidationCase, case_parameters
from fsi.validation.floating_box2d import FloatingBox2D, FloatingBox2DConfig


@dataclass(frozen=True)
class AdapterSwapConfig:
    floating_end_time_s: float = 1.0
    column_m: float = 0.4
    tank_length_m: float = 2.0
    car_width_m: float = 0.12
    car_height_m: float = 0.06
    car_density_kg_m3: float = 600.0
    car_positions_m: tuple[float, float] = (0.9, 1.3)
    contact_end_time_s: float = 1.5
    sample_interval_s: float = 0.005
    backends: tuple[str, str] = ("builtin", "pybullet")


class AdapterSwap(ValidationCase):
    name = "adapter_swap"
    dim = 2
    description = "the same floating-box and dam-break-with-two-cars scenes on the builtin and pybullet backends"
    not_one_run = ("adapter_swap compares four runs (two scenes, each on the builtin and the pybullet backend), "
                   "not one run: fsi validate adapter_swap runs and compares them")
    has_error_metrics = False

    def __init__(self, config: AdapterSwapConfig = AdapterSwapConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        return 0.01

    def end_time_s(self) -> float:
        return self.config.contact_end_time_s

    def build(self, dp: float) -> Case:
        """The larger of the two scenes (the contact one): what a spacing is
        checked against (fsi advise, fsi study)."""
        return self.build_contact(dp)

    def build_floating(self, dp: float) -> Case:
        box = FloatingBox2D(FloatingBox2DConfig(), **self.scheme)
        case = box.build(dp)
        spec = case.bodies[0]
        case.bodies[0] = replace(spec, dofs=DegreesOfFreedom.planar_xz())
        return case

    def build_contact(self, dp: float) -> Case:
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp, sound_speed_m_s=dam_break_sound_speed(c.column_m),
            artificial_viscosity_alpha=0.05)
        builder = CaseBuilder(parameters)
        builder.add_fluid_block((0, 0, 0), (c.column_m, 0, c.column_m))
        builder.add_tank((0, 0, 0), (c.tank_length_m, 0, 2 * c.column_m))
        for i, x in enumerate(c.car_positions_m):
            # resting one dp above the floor, so that neither contact model starts loaded
            builder.add_body(f"car{i}", box_prism(c.car_width_m, c.car_height_m, (x, 0.0, 0.5 * c.car_height_m + dp)),
                             density_kg_m3=c.car_density_kg_m3, friction=0.3)
        return builder.build("adapter_swap_contact")

    def _trajectories(self, case: Case, backend: str, end_time_s: float, progress: bool):
        """(times, positions (T, B, 3), orientations (T, B, 4), result) on one backend."""
        def measure(sim):
            states = sim.coupling.states
            return {"position": [s.position_m for s in states], "orientation": [s.orientation_wxyz for s in states]}

        recorder = Recorder(measure, self.config.sample_interval_s)
        scene = Scene(name=case.name, case=case, config=self.config, end_time_s=end_time_s, output_interval_s=None,
                      sample_interval_s=math.inf, guards=GuardLimits(), recorder=recorder)
        result = run_scene(scene, adapter=backend, progress=progress)
        return recorder.column("time_s"), recorder.column("position"), recorder.column("orientation"), result

    @staticmethod
    def _compare(a, b, size):
        """(max position difference / size, max angle [deg], the last sample time
        before the position difference first passes 0.05 of the size)."""
        ta, pa, qa, _ = a
        tb, pb, qb, _ = b
        common = ta[ta <= min(ta[-1], tb[-1])]
        angle = 0.0
        worst = np.zeros(len(common))
        for body in range(pa.shape[1]):
            for d in range(3):
                diff = np.abs(np.interp(common, ta, pa[:, body, d]) - np.interp(common, tb, pb[:, body, d]))
                worst = np.maximum(worst, diff / size)
            nearest = np.searchsorted(tb, common).clip(0, len(tb) - 1)
            for k, t in enumerate(common):
                angle = max(angle, math.degrees(angle_between(qa[k, body], qb[nearest[k], body])))
        apart = np.flatnonzero(worst > 0.05)
        agree_until = float(common[-1]) if not len(apart) else float(common[max(apart[0] - 1, 0)])
        return float(worst.max()), angle, agree_until

    def run(self, dp=None, end_time_s=None, progress=False, plot_path=None, adapter=None) -> RunResult:
        c = self.config
        dp = dp if dp is not None else self.default_dp()
        floating = [self._trajectories(self.build_floating(dp), b, c.floating_end_time_s, progress) for b in c.backends]
        contact_end = end_time_s or c.contact_end_time_s
        contact_cases = [self.build_contact(dp) for _ in c.backends]     # each run moves its own particles
        particles = contact_cases[0].state.count
        contact = [self._trajectories(case_, b, contact_end, progress) for case_, b in zip(contact_cases, c.backends)]
        box = FloatingBox2DConfig()
        free_diff, free_angle, _ = self._compare(*floating, max(box.box_width_m, box.box_height_m))
        contact_diff, contact_angle, agree_until = self._compare(*contact, max(c.car_width_m, c.car_height_m))
        metrics = {"swap_position_diff": free_diff, "swap_position_diff_contact": contact_diff,
                   "swap_angle_diff_deg": max(free_angle, contact_angle),
                   "swap_angle_diff_deg_no_contact": free_angle,
                   "swap_agree_until_s_contact": agree_until}
        summaries = [run[3] for run in floating + contact]
        if plot_path is not None:
            self._plot(contact, Path(plot_path))
        status = "completed" if all(s.status == "completed" for s in summaries) else \
            "; ".join(s.status for s in summaries if s.status != "completed")
        return RunResult(
            name=self.name, dp=dp, dim=2, particles=particles, steps=sum(s.steps for s in summaries),
            sim_time_s=contact_end, wall_s=sum(s.wall_s for s in summaries), metrics=metrics,
            removed_fluid=sum(s.removed_fluid for s in summaries), leaked_fluid=sum(s.leaked_fluid for s in summaries),
            reference={"swap_position_diff": "<= 0.05 (no contact)",
                       "swap_position_diff_contact": "measured; contact can be chaotic"},
            passed=status == "completed" and free_diff <= 0.05, status=status,
            notes={"backends": list(c.backends)})

    def _plot(self, contact, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        figure, axis = plt.subplots(figsize=(7, 4))
        for (t, p, _, _), backend, style in zip(contact, self.config.backends, ("-", "--")):
            for body in range(p.shape[1]):
                axis.plot(t, p[:, body, 0], style, label=f"car{body} x, {backend}")
        axis.set(xlabel="t [s]", ylabel="x [m]", title="dam break pushing two boxes: builtin against pybullet")
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
