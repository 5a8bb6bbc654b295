"""A 3D dam break against a box: DualSPHysics's CaseDambreak geometry (a
column 0.4 x 0.67 x 0.3 m at one end of a tank 1.6 x 0.67 x 0.4 m, a box
0.12 x 0.12 x 0.45 m standing on the floor at x = 0.9, y = 0.24 m) with fsi's
default scheme, run for 1.5 s: the impact on the box, the run-up on the far
wall and the wave back. At dp 0.017 m the column is about 18 particles deep.

This is a check of the walls, not a comparison with an experiment: passed
when no fluid is ever found inside the tank's walls or the box (`leaked`,
fsi.sph.guards) and none leaves the domain but over the walls' crest
(`escaped_fluid`), with DBC or mDBC (`fsi validate dambreak_box3d --wall
mdbc --mdbc-slip free_slip`). The tank is open and as high as
CaseDambreak's, 0.4 m: the run-up on the far wall can spill water over its
crest, which then falls outside the tank and leaves the domain; that is
overtopping, not a leak, and is reported as `overtopped_fluid` (the removed
particles seen on or past the crest), and such water found inside a wall
afterwards, pressed into it from outside, is `overtopped_into_walls`, not
`leaked`. Fluid cannot cross a wall without being found in it: the guard
looks every step, and a wall (four particles thick by default, one at the
thinnest) takes tens of steps to cross. The force on the box and the
water's height over the floor are reported.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.config import dam_break_sound_speed
from fsi.run.measurements import StructureLoad
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import Recorder, ValidationCase, case_parameters


@dataclass(frozen=True)
class DamBreakBox3DConfig:
    column_m: tuple[float, float, float] = (0.4, 0.67, 0.3)
    tank_m: tuple[float, float, float] = (1.6, 0.67, 0.4)
    box_lower_m: tuple[float, float, float] = (0.9, 0.24, 0.0)
    box_size_m: tuple[float, float, float] = (0.12, 0.12, 0.45)
    gravity_m_s2: float = 9.81
    end_time_s: float = 1.5
    #: [m] H / dp = 17.6, the depth the wall issue was measured at
    particle_spacing_m: float = 0.017


def dam_break_box_case(config: DamBreakBox3DConfig, dp: float, **scheme) -> Case:
    c = config
    parameters = case_parameters(scheme, dim=3, particle_spacing_m=dp,
                                 sound_speed_m_s=dam_break_sound_speed(c.column_m[2], c.gravity_m_s2),
                                 gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0, 0, 0), c.column_m)
    builder.add_tank((0, 0, 0), c.tank_m)
    upper = tuple(low + size for low, size in zip(c.box_lower_m, c.box_size_m))
    builder.add_boundary_block(c.box_lower_m, upper, name="box")
    return builder.build("dambreak_box3d")


class DamBreakBox3D(ValidationCase):
    name = "dambreak_box3d"
    dim = 3
    description = "3D dam break against a box (CaseDambreak's geometry): no fluid through the walls"

    def __init__(self, config: DamBreakBox3DConfig = DamBreakBox3DConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        return self.config.particle_spacing_m

    def build(self, dp: float) -> Case:
        return dam_break_box_case(self.config, dp, **self.scheme)

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def recorder(self, case: Case) -> Recorder:
        load = StructureLoad("box_load", "box")
        dp = case.parameters.particle_spacing_m
        tank = np.asarray(self.config.tank_m, dtype=float)

        def measure(simulation):
            state = simulation.state
            fluid = state.fluid
            force = load.sample(simulation, simulation.cells)["force_n"]
            # the water's height against the box's front face, over a strip one box wide
            x0, y0, _ = self.config.box_lower_m
            strip = fluid & (np.abs(state.position[:, 0] - (x0 - 2 * dp)) < 2 * dp) \
                & (state.position[:, 1] > y0) & (state.position[:, 1] < y0 + self.config.box_size_m[1])
            height = float(state.position[strip, 2].max()) + 0.5 * dp if strip.any() else 0.0
            return {"box_force_x_n": float(force[0]), "front_height_m": height}
        return CrestRecorder(measure, interval_s=0.005, tank_m=tank, dp=dp)

    def judge(self, record: RunRecord) -> Verdict:
        summary, recorder = record.summary, record.recorder
        force = recorder.column("box_force_x_n")
        force = force[np.isfinite(force)]          # the sample at t = 0 has no rates yet
        overtopped = recorder.removed_over_crest()
        escaped = max(summary.removed_fluid - overtopped, 0)
        outside_in = len(recorder.leaked_after_overtopping)
        leaked = summary.leaked_fluid - outside_in
        metrics = {"leaked": leaked, "escaped_fluid": escaped, "removed_fluid": summary.removed_fluid,
                   "overtopped_fluid": overtopped, "overtopped_into_walls": outside_in,
                   "peak_box_force_x_n": float(force.max()) if len(force) else float("nan"),
                   "peak_front_height_m": float(recorder.column("front_height_m").max())}
        reference = {"leaked": "0", "escaped_fluid": "0", "removed_fluid": "reported",
                     "overtopped_fluid": "reported", "overtopped_into_walls": "reported", "peak_box_force_x_n": "reported",
                     "peak_front_height_m": "reported"}
        return Verdict(metrics, reference, leaked == 0 and escaped == 0)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        t = recorder.column("time_s")
        figure, (force_axis, height_axis) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
        force_axis.plot(t, recorder.column("box_force_x_n"))
        force_axis.set(ylabel="force on the box, x [N]", title="3D dam break against a box")
        height_axis.plot(t, recorder.column("front_height_m"))
        height_axis.set(xlabel="t [s]", ylabel="water at the box's face [m]")
        for axis in (force_axis, height_axis):
            axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)


class CrestRecorder(Recorder):
    """The case's series, and which fluid particles were ever seen on or
    past the tank walls' crest (horizontally outside the tank's inside, at
    most half a spacing below the crest), which were there at the start and
    which are there now, looked at every step, so that the removed ones that
    overtopped are told from any other; and which of the fluid the guard
    found inside a wall had been over the crest before: water that spilled
    over and ran down a wall's outside, which has no mDBC surface of its
    own (its particles mirror into the tank), and was pressed into it from
    there (measured: 1 particle into the far wall's outside, three-layer
    free-slip mDBC walls at dp 0.017 m)."""

    def __init__(self, measure, interval_s: float, tank_m: np.ndarray, dp: float):
        """tank_m: the inside's extent (3,) [m] from the origin."""
        super().__init__(measure, interval_s)
        self.tank_m, self.dp = tank_m, dp
        self.initial: set[int] = set()
        self.present: set[int] = set()
        self.over_crest: set[int] = set()
        self.leaked: set[int] = set()
        self.leaked_after_overtopping: set[int] = set()

    def __call__(self, simulation) -> None:
        # inside a wall and on or past the crest exclude each other at one instant (the wall
        # counts half a spacing below the crest): over_crest holds the earlier steps here
        if len(simulation.leaked_identities) != len(self.leaked):
            found = simulation.leaked_identities - self.leaked
            self.leaked_after_overtopping.update(found & self.over_crest)
            self.leaked |= found
        state = simulation.state
        fluid = state.fluid
        position, identity = state.position[fluid], state.identity[fluid]
        outside = np.any((position[:, :2] < 0.0) | (position[:, :2] > self.tank_m[:2]), axis=1)
        on_crest = outside & (position[:, 2] > self.tank_m[2] - 0.5 * self.dp)
        self.over_crest.update(identity[on_crest].tolist())
        if not self.initial:
            self.initial = set(identity.tolist())
        if len(identity) != len(self.present) or not self.present:
            self.present = set(identity.tolist())
        super().__call__(simulation)

    def removed_over_crest(self) -> int:
        """How many of the fluid particles gone by now had been on or past the crest."""
        return len((self.initial - self.present) & self.over_crest)

    def checkpoint_state(self) -> dict:
        return {**super().checkpoint_state(), "initial": sorted(self.initial), "present": sorted(self.present),
                "over_crest": sorted(self.over_crest), "leaked": sorted(self.leaked),
                "leaked_after_overtopping": sorted(self.leaked_after_overtopping)}

    def restore_state(self, state: dict) -> None:
        super().restore_state(state)
        self.initial, self.present = set(state["initial"]), set(state["present"])
        self.over_crest = set(state["over_crest"])
        self.leaked = set(state.get("leaked", ()))
        self.leaked_after_overtopping = set(state.get("leaked_after_overtopping", ()))
