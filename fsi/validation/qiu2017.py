"""Qiu et al. (2017) blocks in a tank of water: a light block rising from
the floor (`buoyant_block_rising`) and a heavy block sinking from the free
surface (`block_sinking`).

y_error = RMS(y_sim - y_exp) / block height, y the block centroid height above
the tank floor, at the experiment's sample times.

Set-up assumptions (the data files' set-up is second-hand, from public
scripts of the cases, and is completed here):
- Rising block: a 3D wooden block 49 (x) x 48 (y) x 24 (z) mm, 800.52 kg/m^3,
  on the floor of a 150 x 140 mm tank with 52 mm of water (the public 3D
  script's figures). It is 3D, not a 2D section: with its impulsive
  potential-flow added mass in this tank (fsi.validation.potential_flow), the block
  accelerates from rest at 0.46-0.91 m/s^2 with its bottom 2-14 mm off the
  floor, where the 2D prism gets 0.24-0.56 m/s^2. Neither reaches the
  experiment's 1.3-1.6 m/s^2 over t = 0.1-0.2 s: the experiment rises
  faster than any flow of this set-up allows (`speed_over_energy_bound_*`,
  below). The experiment oscillates about a centroid height of
  43.2 mm (the mean of its last peaks and troughs), which 52 mm of water puts
  at 44.3 mm in 3D (the 0.0481 m of its last sample is a crest, not the rest
  position). The block starts `start_gap_m` (at least one dp) above the floor
  with water under it (a block flat on a DBC floor would first have to be
  reached by water from the sides). `--dim 2` runs the 2D section (a prism
  49 x 24 mm in a 150 mm tank).
- Sinking block (20 x 20 mm, 2120 kg/m^3): a 2D section, centre at the free
  surface of 131 mm of water (built as whole dp layers: 132 mm at dp = 2 mm,
  the centre 1 mm under the surface), centred in the tank; the run ends when the
  experiment's block has reached the floor (0.40 s). (A 20 mm cube would sink
  much faster than the experiment's block: a drag and added-mass model with
  Cd = 1.05 and Ca = 0.7 puts it on the floor by 0.3 s.)
Both are free in the plane (x, z and rotation about y) in 2D, and in all six
degrees of freedom in 3D.

The rising block also reports `water_on_top`, reported only: the fluid
resting on its top face (within one kernel support above it, over its
footprint, in the block's frame), as a fraction of the block's mass, averaged
over the run's second half. Water left on the top adds weight: a block
carrying it floats lower and heaves slower. And it reports `heave_period_s`
(reported only), the mean spacing of its crests and of its troughs, against
the experiment's (0.365 s) and the linear potential-flow period of the block
floating in this tank (fsi.validation.potential_flow), so that an error in the clock
reads apart from one in the level.

Both the experiment and the run are checked against energy
(`speed_over_energy_bound_experiment`, `_simulation`, reported only): while
the block is under water, the buoyancy it has released can at most have
become its own and the water's kinetic energy, the water's at least that of
the impulsive added mass (fsi.validation.potential_flow.rise_speed_bound_m_s). The
figure is the least time that allows for a climb between two samples over
the time the climb took; above 1, the motion had energy from elsewhere.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.config import dam_break_sound_speed
from fsi.build.geometry import box_mesh, box_prism
from fsi.validation.potential_flow import FloatingBox, Tank, rise_speed_bound_m_s, tank_modes
from fsi.bodies.rotation import to_matrix
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import (Recorder, ValidationCase, case_parameters, reference_table, swing_period,
                                   swing_turns)


@dataclass(frozen=True)
class BlockConfig:
    block_width_m: float            # along x
    block_height_m: float           # along z
    block_density_kg_m3: float
    water_level_m: float            # still-water level with the block where it starts
    start_centre_height_m: float    # block centroid above the floor at t = 0 (before any gap)
    tank_width_m: float = 0.15
    dim: int = 2                    # the experiment's: 3 for a block of finite length along y
    block_depth_m: float = 0.0      # along y, 3D only
    tank_depth_m: float = 0.14      # along y, 3D only
    # physical (laminar, Lo & Shao) viscosity instead of Monaghan's, whose
    # effective viscosity alpha h c0 / 8 is 40 x water's even at alpha = 0.01
    # and dp = 2 mm (y_error sinking / rising in 2D: 0.34 / 0.38 with alpha
    # 0.01, 0.27 / 0.35 laminar with Fourtakas diffusion)
    viscosity_alpha: float = 0.0
    laminar_viscosity_m2_s: float = 1.0e-6
    start_gap_m: float = 0.004      # water under a block that starts on the floor (at least one dp)
    gravity_m_s2: float = 9.81
    end_time_s: float = 1.45

    @property
    def starts_on_floor(self) -> bool:
        return self.start_centre_height_m <= 0.5 * self.block_height_m + 1e-12


def mass_on_top(position, mass, fluid, centre, orientation_wxyz, half_extents, layer_m) -> float:
    """Fluid mass [kg, or kg/m in 2D] on a box's top face: the particles
    (`fluid` a boolean mask) over the face, within layer_m above it, in the
    box's own frame (centre and orientation body -> world, half_extents
    along its x, y, z; a 2D section's y extent is not tested)."""
    local = (position[fluid] - centre) @ to_matrix(orientation_wxyz)     # R^T (r - R0), row by row
    over = (np.abs(local[:, 0]) < half_extents[0]) & (local[:, 2] > half_extents[2]) & (
        local[:, 2] < half_extents[2] + layer_m)
    if half_extents[1] > 0.0:
        over &= np.abs(local[:, 1]) < half_extents[1]
    return float(mass[fluid][over].sum())


RISING = BlockConfig(block_width_m=0.049, block_height_m=0.024, block_density_kg_m3=800.52,
                     water_level_m=0.052, start_centre_height_m=0.012, end_time_s=1.5,
                     dim=3, block_depth_m=0.048)
SINKING = BlockConfig(block_width_m=0.02, block_height_m=0.02, block_density_kg_m3=2120.0,
                      water_level_m=0.131, start_centre_height_m=0.131, end_time_s=0.41)


class Qiu2017Block(ValidationCase):

    def __init__(self, name: str, config: BlockConfig, data_file: str, description: str,
                 scheme_defaults: dict | None = None, reported_only: str = "", **scheme):
        self.name = name
        self.reported_only = reported_only
        self.config = config
        self.data_file = data_file
        self.description = description
        self.dim = config.dim
        self.dims = (3, 2) if config.dim == 3 else (2,)
        self.scheme = {"density_diffusion": "fourtakas", "laminar_viscosity_m2_s": config.laminar_viscosity_m2_s,
                       **(scheme_defaults or {}), **scheme}

    def in_dimension(self, dim: int) -> "Qiu2017Block":
        """The 2D section (x-z) of a 3D block case."""
        section = Qiu2017Block(self.name, self.config, self.data_file, self.description,
                               reported_only=self.reported_only, **self.scheme)
        section.dim = dim
        return section

    def default_dp(self) -> float:
        # 3D: finer is not closer. At 3.06 mm the rising block's heave is damped
        # harder and its y_error is 0.179 against 0.134 (docs/validation.md)
        return 0.004 if self.dim == 3 else 0.002

    def build(self, dp: float) -> Case:
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=self.dim, particle_spacing_m=dp,
            sound_speed_m_s=dam_break_sound_speed(c.water_level_m, c.gravity_m_s2),
            artificial_viscosity_alpha=c.viscosity_alpha,
            gravity_m_s2=(0.0, 0.0, -c.gravity_m_s2))
        builder = CaseBuilder(parameters)
        width, depth, level = self._tank_as_built(dp, self.dim)
        freeboard = math.ceil(0.05 / dp) * dp
        builder.add_fluid_block((0, 0, 0), (width, depth, level))
        builder.add_tank((0, 0, 0), (width, depth, level + freeboard))
        centre = (0.5 * width, 0.5 * depth,
                  c.start_centre_height_m + (max(c.start_gap_m, dp) if c.starts_on_floor else 0.0))
        if self.dim == 3:
            mesh = box_mesh((c.block_width_m, c.block_depth_m, c.block_height_m), centre)
        else:
            mesh = box_prism(c.block_width_m, c.block_height_m, centre)
        builder.add_body("block", mesh, density_kg_m3=c.block_density_kg_m3)
        return builder.build(self.name)

    def _tank_as_built(self, dp: float, dim: int) -> tuple[float, float, float]:
        """The tank's x and y extents (y 0 in 2D) and the water level [m],
        as whole particle spacings."""
        c = self.config
        depth = round(c.tank_depth_m / dp) * dp if dim == 3 else 0.0
        return round(c.tank_width_m / dp) * dp, depth, round(c.water_level_m / dp) * dp

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def recorder(self, case: Case) -> Recorder:
        c = self.config
        half_extents = 0.5 * np.array([c.block_width_m, c.block_depth_m if case.parameters.dim == 3 else 0.0,
                                       c.block_height_m])
        layer = case.parameters.support_radius_m

        def measure(simulation):
            body = simulation.coupling.states[0]
            # the whole rotation from the start (about y in 2D)
            w, x, y, z = body.orientation_wxyz
            row = {"block_x_m": float(body.position_m[0]), "block_y_m": float(body.position_m[2]),
                   "block_angle_rad": float(2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w)))}
            if c.starts_on_floor:
                state = simulation.state
                row["water_on_top_kg"] = mass_on_top(state.position, state.mass, state.fluid,
                                                     body.position_m, body.orientation_wxyz, half_extents, layer)
            return row
        return Recorder(measure, interval_s=0.002)

    def judge(self, record: RunRecord) -> Verdict:
        case, recorder, summary = record.case, record.recorder, record.summary
        _, data = reference_table(self.data_file)
        t = recorder.column("time_s")
        # a digitised first point a hair before t = 0 is the start
        sample_t = np.clip(data[:, 0], 0.0, None)
        covered = sample_t <= t[-1] + 1e-9
        y_error = float("nan")        # where the run stopped before the data's end
        if covered.all():
            simulated = np.interp(sample_t, t, recorder.column("block_y_m"))
            y_error = float(np.sqrt(np.mean((simulated - data[:, 1]) ** 2)) / self.config.block_height_m)
        metrics = {"y_error": y_error,
                   "max_abs_angle_deg": float(np.degrees(np.abs(recorder.column("block_angle_rad")).max()))}
        reference = {"y_error": "<= 0.10 (Qiu et al. 2017 experiment)"}
        if self.config.starts_on_floor and not covered.all():
            # a run shorter than the data (a few steps of `fsi run`): its rise is not done, and the
            # reported-only checks below cost a minute of potential-flow solves, so they are left out
            for name in ("heave_period_s", "speed_over_energy_bound_experiment", "speed_over_energy_bound_simulation",
                         "water_on_top"):
                metrics[name] = float("nan")
                reference[name] = "not computed: the run ends before the experiment's data do"
        elif self.config.starts_on_floor:
            least_swing = 0.05 * self.config.block_height_m
            metrics["heave_period_s"] = swing_period(swing_turns(t, recorder.column("block_y_m"), least_swing))
            reference["heave_period_s"] = (
                f"{swing_period(swing_turns(data[:, 0], data[:, 1], least_swing)):.3f} (experiment's crests and troughs); "
                f"{self.linear_heave_period_s(case):.3f} (linear potential flow, the block floating in this tank); "
                "reported only")
            for who, times, heights in (("experiment", data[:, 0], data[:, 1]),
                                        ("simulation", t, recorder.column("block_y_m"))):
                metrics[f"speed_over_energy_bound_{who}"] = self.speed_over_energy_bound(times, heights, case)
            reference["speed_over_energy_bound_experiment"] = reference["speed_over_energy_bound_simulation"] = (
                "reported only: <= 1 for any flow of this set-up (fsi.validation.potential_flow.rise_speed_bound_m_s): "
                "the least time the energy bound allows for the climb between two samples 0.02 s or more apart, "
                "over the time taken")
            second_half = t >= 0.5 * t[-1]
            metrics["water_on_top"] = float(np.mean(recorder.column("water_on_top_kg")[second_half])
                                            / case.bodies[0].mass.mass_kg)
            reference["water_on_top"] = "reported only: fluid on the top face per block mass, second half of the run"
        return Verdict(metrics, reference, y_error <= 0.10)

    def linear_heave_period_s(self, case: Case) -> float:
        """The small-amplitude heave period of the block floating in the
        case's tank, at the still level it floats at (the water that the
        rise leaves is the same volume)."""
        c = self.config
        dp = case.parameters.particle_spacing_m
        three_d = case.parameters.dim == 3
        length, width, filled = self._tank_as_built(dp, case.parameters.dim)
        width = width if three_d else 1.0                          # a 2D section: per metre
        waterplane = c.block_width_m * (c.block_depth_m if three_d else 1.0)
        block = self._potential_flow_block(case)
        level = filled - waterplane * (c.block_height_m - block.draft_m) / (length * width)
        tank = Tank(length_m=length, water_depth_m=level, width_m=width if three_d else None,
                    gravity_m_s2=c.gravity_m_s2)
        # 4 mm in 3D: 1 % over the grid-converged 0.368 s, in 15 s; 1 mm in 2D
        spacing = c.block_height_m / (6 if three_d else 24)
        return tank_modes(tank, grid_spacing_m=spacing, box=block).heave_period_s()

    def _potential_flow_block(self, case: Case) -> FloatingBox:
        """The block as fsi.validation.potential_flow describes it, centred in its tank
        (its x-z section in 2D)."""
        c = self.config
        return FloatingBox(length_m=c.block_width_m, height_m=c.block_height_m,
                           relative_density=c.block_density_kg_m3 / case.parameters.reference_density_kg_m3,
                           width_m=c.block_depth_m if case.parameters.dim == 3 else None)

    def speed_over_energy_bound(self, t, y, case: Case, least_interval_s: float = 0.02) -> float:
        """How much faster the block (t, y: its centroid's heights) rose over
        its first submerged rise than any flow of this set-up allows: the
        largest ratio, over pairs of samples at least least_interval_s apart,
        of the least time in which the energy bound lets it climb from the
        one to the other, integral dy / U_max(y), to the time it took. The
        bound (fsi.validation.potential_flow.rise_speed_bound_m_s) is that of the block
        level and centred in the set-up's tank, released at rest at y[0],
        while its top is under water. Above 1, the motion took energy that
        no flow of this set-up can give it."""
        from scipy.integrate import cumulative_trapezoid

        c = self.config
        three_d = case.parameters.dim == 3
        tank = Tank(length_m=c.tank_width_m, water_depth_m=c.water_level_m,
                    width_m=c.tank_depth_m if three_d else None, gravity_m_s2=c.gravity_m_s2)
        block = self._potential_flow_block(case)
        t, bottom = np.asarray(t, dtype=float), np.asarray(y, dtype=float) - 0.5 * c.block_height_m
        start, highest = max(float(bottom[0]), 0.0), c.water_level_m - c.block_height_m - 0.001
        surfaced = np.flatnonzero(bottom > highest)
        rise = slice(0, surfaced[0] if len(surfaced) else len(t))
        t, bottom = t[rise], bottom[rise]
        # the bound at a dozen heights (a grid of a sixteenth of the block's
        # height puts the added mass 2 % above its converged value), and
        # T(z) = integral dz / U_max from the first of them
        nodes = np.geomspace(start + 1e-3, highest, 12)
        bound = rise_speed_bound_m_s(tank, block, start, nodes, grid_spacing_m=c.block_height_m / 16)
        fine = np.linspace(nodes[0], highest, 400)
        slowness = 1.0 / np.interp(fine, nodes, bound)
        least_time = cumulative_trapezoid(slowness, fine, initial=0.0)
        counted = bottom >= nodes[0]
        t, at = t[counted], np.interp(bottom[counted], fine, least_time)
        ratio = 0.0
        for j in range(len(t)):
            earlier = t <= t[j] - least_interval_s
            if earlier.any():
                ratio = max(ratio, float(((at[j] - at[earlier]) / (t[j] - t[earlier])).max()))
        return ratio

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        _, data = reference_table(self.data_file)
        figure, axis = plt.subplots(figsize=(7, 4))
        axis.plot(recorder.column("time_s"), recorder.column("block_y_m") * 1000,
                  label=f"fsi {case.parameters.dim}D, dp = {case.parameters.particle_spacing_m * 1000:g} mm")
        axis.plot(data[:, 0], data[:, 1] * 1000, "ko", ms=3, label="Qiu et al. (2017), experiment")
        axis.set(xlabel="t [s]", ylabel="centroid height [mm]", title=self.description)
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)


def BuoyantBlockRising(**scheme) -> Qiu2017Block:
    # mDBC: with plain DBC the 2D section's block rises slower and its heave is damped more
    return Qiu2017Block("buoyant_block_rising", RISING, "qiu2017_buoyant_block_rising_2d_y.csv",
                        "Qiu et al. (2017) light block rising from the tank floor",
                        scheme_defaults={"wall_treatment": "mdbc"},
                        reported_only="second-hand set-up; the data climb faster than any flow of it allows "
                                      "(the energy bound: speed_over_energy_bound_experiment 1.34 > 1)", **scheme)


def BlockSinking(**scheme) -> Qiu2017Block:
    return Qiu2017Block("block_sinking", SINKING, "qiu2017_sinking_block_2d_y.csv",
                        "Qiu et al. (2017) heavy block sinking from the free surface (2D)",
                        reported_only="second-hand set-up (water depth, release and block from public scripts); "
                                      "a 20 mm block of the stated density reaches the floor well before the data",
                        **scheme)
