"""The floating ship section of Sundsdal, Greco, Hanssen & Lugni (2025): a 2D
section across a 0.6 m wave flume, free in sway, heave and roll on a rig
with two sway springs. The set-up is first-hand and complete (the data's
experimental_setup.md; CC0 data and figures from the authors' repository),
and is built here per metre of the section's length (2D, x-z plane: x along
the flume, the section's beam along x, roll about y).

The model (experimental_setup.md, "The model" and "Scenario B"):
- beam B 0.40 m, depth D 0.256 m, design draft 0.20 m, bilge radius 0.0512 m,
  length across the flume 0.586 m (a 7 mm gap each side, not modelled);
- 46.8 kg, KG 0.106 m (the heel test's; 0.108 planned), roll radius of
  gyration 0.36 B about the centre of mass;
- the rig: two sway springs of 30 N/m (C_sway 59.7 N/m, the mean of the four
  offset tests, 59.21-60.88), 0.303 kg of guide blocks moving in sway only,
  linear damping 8.70 N s/m measured in sway and assumed the same in heave;
  the 0.2-0.5 N of static friction in sway is not modelled.
Per metre: each mass, stiffness and damping over 0.586 m. At 1000 kg/m^3 the
section's 79.9 kg/m floats 2.5 mm deeper than 0.20 m (0.2025 m: the mass and
the design draft of the table differ by 1.2 %); it starts at that draft.

Decay (floating_section_decay): the section released in still water 1.0 m
deep, once from a heave offset, once from a roll offset, in a tank with a
damping zone at each end. The natural period is the mean spacing of the
crests and of the troughs over the first `judged_cycles` cycles (a turn
counts once the motion has swung back from it by `least_swing` of the
offset),
    heave_period_error = |T_heave - 1.17 s| / 1.17 s,
    roll_period_error  = |T_roll - 1.26 s| / 1.26 s
(the decay tests of experimental_setup.md, "Scenario B").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fsi.bodies.restraint import BodyRig
from fsi.bodies.types import MassProperties
from fsi.build.case import Case, CaseBuilder
from fsi.build.geometry import polygon_prism
from fsi.config import ConfigError
from fsi.run.runner import RunResult
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import (PartRun, Recorder, ValidationCase, case_parameters, combined_result,
                                   swing_period, swing_turns)

GRAVITY = 9.81

#: mDBC walls (Monaghan's alpha 0.01 as for waves): with DBC the fluid stands off the hull by its
#: gap, the waterplane is wider and the roll stiffer, and alpha's viscosity (1,000 x water's at
#: dp 20 mm) damps the roll: the roll release's period read 1.097 s with DBC, 1.222 s with mDBC
#: (1.217 s with DBC, laminar viscosity and Fourtakas diffusion instead of alpha) against 1.26 s
SCHEME_DEFAULTS = {"wall_treatment": "mdbc"}


@dataclass(frozen=True)
class SectionModel:
    """The model and its rig as measured (experimental_setup.md); lengths in m."""
    beam_m: float = 0.40
    depth_m: float = 0.256
    bilge_radius_m: float = 0.0512
    length_m: float = 0.586                # across the flume: the per-metre divisor
    mass_kg: float = 46.8
    centre_of_mass_above_keel_m: float = 0.106
    roll_gyration_over_beam: float = 0.360
    sway_stiffness_n_m: float = 59.7       # both springs: mean of 59.21, 59.36, 59.43, 60.88
    rig_sway_mass_kg: float = 0.303
    rig_damping_n_s_m: float = 8.70        # sway, measured; heave, assumed the same

    @property
    def mass_per_metre_kg(self) -> float:
        return self.mass_kg / self.length_m

    def draft_m(self, water_density_kg_m3: float = 1000.0) -> float:
        """The draft at which the section floats: its mass per metre displaced."""
        corner = (1 - math.pi / 4) * self.bilge_radius_m ** 2
        return (self.mass_per_metre_kg / water_density_kg_m3 + 2 * corner) / self.beam_m

    def outline_xz(self, sections_per_bilge: int = 16) -> np.ndarray:
        """(V, 2) m: the section's outline, keel at z = 0, centred on x = 0,
        counter-clockwise, the bilges as arcs."""
        half, r = 0.5 * self.beam_m, self.bilge_radius_m
        arc = np.linspace(0.0, 0.5 * math.pi, sections_per_bilge + 1)
        starboard = np.stack([half - r + r * np.sin(arc), r - r * np.cos(arc)], axis=1)   # keel to side
        port = np.stack([-(half - r) - r * np.cos(arc), r - r * np.sin(arc)], axis=1)     # side to keel
        return np.concatenate([port, starboard, [[half, self.depth_m], [-half, self.depth_m]]])

    def mass_properties(self, keel_centre_xz) -> MassProperties:
        """Per metre: mass, centre of mass KG above the keel, roll inertia m (0.36 B)^2 about y."""
        mass = self.mass_per_metre_kg
        roll = mass * (self.roll_gyration_over_beam * self.beam_m) ** 2
        centre = (keel_centre_xz[0], 0.0, keel_centre_xz[1] + self.centre_of_mass_above_keel_m)
        return MassProperties(mass, centre, np.diag([roll, roll, roll]))

    def rig(self) -> BodyRig:
        """The rig per metre: sway springs, sway and heave damping, the guide blocks' mass in sway."""
        per = 1.0 / self.length_m
        return BodyRig(stiffness_n_m=(self.sway_stiffness_n_m * per, 0.0, 0.0),
                       damping_n_s_m=(self.rig_damping_n_s_m * per, 0.0, self.rig_damping_n_s_m * per),
                       carried_mass_kg=(self.rig_sway_mass_kg * per, 0.0, 0.0))


def wrapped(angle: float) -> float:
    """An angle [rad] brought into [-pi, pi)."""
    return float((angle + math.pi) % (2 * math.pi) - math.pi)


def turn_about_y_rad(orientation_wxyz) -> float:
    """A planar body's rotation about +y [rad] in [-pi, pi), from its quaternion
    (q and -q are the same turn: a backend may give either)."""
    return wrapped(2 * math.atan2(orientation_wxyz[2], orientation_wxyz[0]))


def add_section(builder: CaseBuilder, model: SectionModel, centre_x_m: float, water_level_m: float,
                heave_offset_m: float = 0.0, roll_offset_rad: float = 0.0) -> int:
    """The section floating at its draft with its centre at x, raised by
    heave_offset_m and heeled by roll_offset_rad about its centre of mass
    (positive: about +y); returns the body index."""
    import trimesh
    keel = (centre_x_m, water_level_m - model.draft_m(builder.parameters.reference_density_kg_m3) + heave_offset_m)
    mesh = polygon_prism(model.outline_xz(), (keel[0], 0.0, keel[1]))
    mass = model.mass_properties(keel)
    if roll_offset_rad:
        turn = trimesh.transformations.rotation_matrix(roll_offset_rad, (0, 1, 0), mass.centre_of_mass_m)
        mesh.apply_transform(turn)
        inertia = turn[:3, :3] @ mass.inertia_kg_m2 @ turn[:3, :3].T
        mass = MassProperties(mass.mass_kg, mass.centre_of_mass_m, 0.5 * (inertia + inertia.T))
    return builder.add_body("section", mesh, mass=mass, rig=model.rig())


@dataclass(frozen=True)
class DecayConfig:
    model: SectionModel = SectionModel()
    water_depth_m: float = 1.0
    #: free water between the section's side and the damping zone, and the zone's length [m]:
    #: a heave wave (2.1 m long) out to the zone and back takes 2.2 s, about two cycles, and
    #: the zone (a wavelength) returns little of it
    clear_water_m: float = 1.0
    damping_zone_m: float = 2.0
    heave_offset_m: float = 0.02           # raised (a tenth of the draft)
    roll_offset_deg: float = 5.0
    #: the period is read over the first cycles whose swing is at least `least_swing` of the offset:
    #: heave is damped to a tenth in about two cycles (radiation), after which the SPH's settling
    #: of the section (about 1 mm at dp 20 mm) is as large as the motion
    judged_cycles: int = 2
    least_swing: float = 0.10
    end_time_s: float = 4.5                # 3.5 heave cycles
    artificial_viscosity_alpha: float = 0.01
    sound_speed_over_wave_speed: float = 10.0
    experiment_heave_period_s: float = 1.17
    experiment_roll_period_s: float = 1.26


MODES = ("heave", "roll")


class FloatingSectionDecay(ValidationCase):
    name = "floating_section_decay"
    dim = 2
    description = ("Sundsdal et al. (2025) ship section on its rig, released in still water from a heave and "
                   "from a roll offset: natural periods against the decay tests (1.17 s, 1.26 s)")
    not_one_run = ("floating_section_decay is two runs (a heave release and a roll release, each judged on its "
                   "own period), not one run: fsi validate floating_section_decay runs both (--part heave|roll, one)")
    parts = MODES

    def __init__(self, config: DecayConfig = DecayConfig(), **scheme):
        self.config = config
        self.scheme = {**SCHEME_DEFAULTS, **scheme}

    def default_dp(self) -> float:
        return 0.02

    def tank_length_m(self) -> float:
        c = self.config
        return c.model.beam_m + 2 * (c.clear_water_m + c.damping_zone_m)

    def build_for(self, dp: float, mode: str) -> Case:
        c = self.config
        if mode not in MODES:
            raise ConfigError(f"a decay release is one of {', '.join(MODES)}, not {mode!r}")
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp,
            # over the surface particles' tops (dp/2 above the water) too
            sound_speed_m_s=c.sound_speed_over_wave_speed * math.sqrt(GRAVITY * (c.water_depth_m + dp)),
            artificial_viscosity_alpha=c.artificial_viscosity_alpha,
            gravity_m_s2=(0.0, 0.0, -GRAVITY))
        builder = CaseBuilder(parameters)
        length = round(self.tank_length_m() / dp) * dp
        depth = round(c.water_depth_m / dp) * dp
        builder.add_fluid_block((0, 0, 0), (length, 0, depth))
        builder.add_tank((0, 0, 0), (length, 0, depth + c.model.depth_m))
        zone_start = 0.5 * c.model.beam_m + c.clear_water_m
        centre = 0.5 * length
        for side in (-1.0, 1.0):
            builder.add_damping_zone((centre + side * zone_start, 0, 0), (centre + side * (length / 2), 0, 0))
        add_section(builder, c.model, centre, depth,
                    heave_offset_m=c.heave_offset_m if mode == "heave" else 0.0,
                    roll_offset_rad=math.radians(c.roll_offset_deg) if mode == "roll" else 0.0)
        return builder.build(f"{self.name}_{mode}")

    def build(self, dp: float) -> Case:
        return self.build_for(dp, "heave")

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def recorder(self, case: Case) -> Recorder:
        start = case.bodies[0].initial_state.position_m

        def measure(simulation):
            body = simulation.coupling.states[0]
            return {"sway_m": float(body.position_m[0] - start[0]), "heave_m": float(body.position_m[2] - start[2]),
                    "roll_rad": turn_about_y_rad(body.orientation_wxyz)}
        return Recorder(measure, interval_s=0.005)

    def period_of(self, recorder: Recorder, mode: str) -> float:
        """The mean crest and trough spacing of the released motion over the
        first judged cycles (nan with fewer than three turns)."""
        t = recorder.column("time_s")
        y = recorder.column("heave_m" if mode == "heave" else "roll_rad")
        start = self.config.heave_offset_m if mode == "heave" else math.radians(self.config.roll_offset_deg)
        turns = swing_turns(t, y, least_swing=self.config.least_swing * abs(start))
        return swing_period(turns[:2 * self.config.judged_cycles])

    def run(self, dp=None, end_time_s=None, progress=False, plot_path=None, adapter=None,
            parts: tuple[str, ...] = MODES) -> RunResult:
        """One run per release (those in `parts`); the result combines them."""
        c = self.config
        dp = dp if dp is not None else self.default_dp()
        runs = {}
        for mode in parts:
            sub = self.release(mode)
            runs[mode] = (sub, sub.run(dp=dp, end_time_s=end_time_s, progress=progress, adapter=adapter))
        metrics = {}
        for mode, expected in (("heave", c.experiment_heave_period_s), ("roll", c.experiment_roll_period_s)):
            if mode in runs:
                period = self.period_of(runs[mode][0].last_recorder, mode)
                metrics[f"{mode}_period_error"] = abs(period - expected) / expected
                metrics[f"{mode}_period_s"] = period
        passed = all(math.isfinite(v) and v <= 0.05 for k, v in metrics.items() if k.endswith("_error"))
        if plot_path is not None:
            self._plot(runs, Path(plot_path), dp, adapter)
        kept = ("removed_fluid", "leaked_fluid", "wall_s", "steps", "particles")
        return combined_result(
            self.name, [r for _, r in runs.values()], dp, 2, metrics,
            {"heave_period_error": f"<= 0.05 against {c.experiment_heave_period_s} s (decay test)",
             "roll_period_error": f"<= 0.05 against {c.experiment_roll_period_s} s (decay test)"},
            passed, {mode: {k: getattr(r, k) for k in kept} for mode, (_, r) in runs.items()})

    def release(self, mode: str) -> PartRun:
        """One release (heave or roll) as a run of its own."""
        expected = self.config.experiment_heave_period_s if mode == "heave" else self.config.experiment_roll_period_s

        def judge(record: RunRecord) -> Verdict:
            period = self.period_of(record.recorder, mode)
            error = abs(period - expected) / expected
            return Verdict({f"{mode}_period_s": period, f"{mode}_period_error": error}, {},
                           math.isfinite(error) and error <= 0.05)
        return PartRun(f"{self.name}_{mode}", 2, lambda dp: self.build_for(dp, mode), self.end_time_s(),
                       self.recorder, judge)

    def _plot(self, runs, path: Path, dp: float, adapter: str | None = None) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        c = self.config
        figure, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        offsets = {"heave": c.heave_offset_m, "roll": math.radians(c.roll_offset_deg)}
        for axis, mode, column, scale, unit, period in (
                (axes[0], "heave", "heave_m", 1000.0, "mm", c.experiment_heave_period_s),
                (axes[1], "roll", "roll_rad", 180 / math.pi, "deg", c.experiment_roll_period_s)):
            if mode not in runs:
                continue
            recorder = runs[mode][0].last_recorder
            t = recorder.column("time_s")
            # about the upright position at the design draft: the release starts at its offset
            motion = (recorder.column(column) + offsets[mode]) * scale
            axis.plot(t, motion, label=f"fsi, period {self.period_of(recorder, mode):.3f} s")
            axis.plot(t, offsets[mode] * scale * np.cos(2 * math.pi * t / period), "k--", lw=0.8,
                      label=f"the experiment's period, {period} s (undamped, for the clock)")
            axis.axhline(0.0, color="0.6", lw=0.6)
            axis.set(ylabel=f"{mode} from upright at the draft [{unit}]")
            axis.legend(fontsize=8)
            axis.grid(alpha=0.3)
        axes[1].set(xlabel="t [s]")
        axes[0].set(title=f"floating section decay, dp = {dp * 1000:g} mm, {adapter or 'builtin'} backend")
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
