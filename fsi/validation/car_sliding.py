"""A 3D car side-on to a current that quickens slowly, at three depths well
below flotation: the velocity at which it starts to slide, against the
UFD-stability sliding limit of the Toyota Yaris.

Set-up (lab scale 1:20, Froude similarity), one run per depth h: a straight
channel with a flat floor and two side walls, an inlet (fsi.sph.open_boundary)
imposing the depth h and the velocity U(t) at its upstream end, an outlet
holding the depth h at its downstream end. The parametric Yaris
(fsi.build.vehicles.TOYOTA_YARIS) stands across the channel, its side to the
flow, its interior flooding as the effective-volume model says, on its tyres
(tyre-floor friction 0.3, the backend's contact). The channel starts filled
to h and moving at start_fraction x the reference velocity; the car is held
(RigidBodySpec.held_until_s) while the flow sets up round it, then let go
while U rises linearly to end_fraction x the reference over ramp_s.

Measured, every sample: the approach flow (the depth on two gauge lines and
the mean velocity of the fluid in a box upstream of the car, clear of its
bow wave) and the car's pose. The car has started to slide when its centre
has moved slid_full_m (full scale) in the plane; the sliding velocity is the
approach velocity then, and the depth the approach depth then.

sliding_velocity_error = max over the depths of |v_slide - v_ufd(h)| / v_ufd(h),
v_ufd the UFD-stability limit of the Yaris at the approach depth h (<= 0.25).
A car that never slid has no error (NaN) and fails the case; the fastest
approach velocity it withstood is reported.

Reference: ufd_stability_model_car_limit_states.csv, the Yaris column: the
mechanistic model of Bayon, Valero & Franca (2023), drag coefficient 0.85 on
the submerged side area, friction 0.3, its buoyancy from the effective
volume (a model's output, not an experiment; it was checked against the
full-scale tests of Smith et al. 2019). Its friction 0.3 is the car's
(fsi.build.vehicles.TYRE_FLOOR_FRICTION); its drag coefficient is not
imposed: the SPH computes the drag.

Resolution: dp = 3.75 mm (lab), 7.5 cm full scale, two particles under the
car, as car_flotation (with fewer no water reaches under the car and its
lift is lost); at h = 0.2 m the flow would be 0.05 m above the underfloor,
less than a particle, so the shallowest depth is 0.3 m. The channel is twice
the car's length wide (side walls): the car blocks half of it above the
underfloor, which raises the drag over an unbounded flow's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.build.open_boundaries import thinnest_buffer_m
from fsi.build.vehicles import TOYOTA_YARIS, CarSpecification, add_car
from fsi.config import ConfigError, GuardLimits
from fsi.run.measurements import SurfaceGauges
from fsi.run.runner import RunResult, run_scene
from fsi.run.scene import Scene
from fsi.sph.neighbors import CellList
from fsi.validation.common import Recorder, ValidationCase, case_parameters, reference_table

TOLERANCE = 0.25
GRAVITY_M_S2 = 9.81


@lru_cache(maxsize=1)
def _yaris_sliding_limit() -> tuple[np.ndarray, np.ndarray]:
    """(velocity [m/s], limit depth [m]) of the Yaris, full scale, the table read once."""
    names, data = reference_table("ufd_stability_model_car_limit_states.csv")
    return data[:, names.index("v_ms")], data[:, names.index("h_slide_Yaris_m")]


def ufd_sliding_velocity_m_s(depth_full_m: float) -> float:
    """[m/s] full scale: UFD-stability's sliding limit of the Yaris at a
    depth [m] (full scale), interpolated in its table; NaN outside it."""
    velocity, depth = _yaris_sliding_limit()
    order = np.argsort(depth)                     # the limit depth falls as the velocity rises
    if not depth.min() <= depth_full_m <= depth.max():
        return float("nan")
    return float(np.interp(depth_full_m, depth[order], velocity[order]))


@dataclass(frozen=True)
class CarSlidingConfig:
    car: CarSpecification = TOYOTA_YARIS
    scale: float = 20.0                            # full size / lab size [-]
    depths_full_m: tuple[float, ...] = (0.3, 0.35, 0.4)   # h, full scale [m]
    approach_m: float = 0.06                       # [m] lab, the inlet's plane to the car's upstream side
    wake_m: float = 0.06                           # [m] lab, the car's downstream side to the outlet's plane
    width_over_car_length: float = 2.0             # channel width / car length [-]
    start_fraction: float = 0.6                    # U at t = 0 / the reference sliding velocity
    end_fraction: float = 1.5                      # U at the end of the ramp / the reference
    hold_s: float = 0.3                            # [s] lab: the car held while the flow sets up round it
    ramp_s: float = 1.5                            # [s] lab: U from start to end fraction after the hold
    slid_full_m: float = 0.05                      # [m] full scale: moved this far, the car slides
    viscosity_alpha: float = 0.1
    #: c0 over the fastest the flow gets, U at the end plus the long-wave speed
    sound_speed_over_flow: float = 10.0

    def __post_init__(self):
        if not self.depths_full_m or any(not (0 < h < self.car.height_m) for h in self.depths_full_m):
            raise ConfigError(f"car_sliding: each depth must be between 0 and the car's height, got "
                              f"{self.depths_full_m!r}")
        if not 0 < self.start_fraction < self.end_fraction:
            raise ConfigError("car_sliding: need 0 < start_fraction < end_fraction, got "
                              f"{self.start_fraction!r} and {self.end_fraction!r}")
        for name in ("scale", "approach_m", "wake_m", "hold_s", "ramp_s", "slid_full_m"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"car_sliding: {name} must be positive, got {getattr(self, name)!r}")
        if self.width_over_car_length <= 1:
            raise ConfigError("car_sliding: the channel must be wider than the car is long, got "
                              f"width_over_car_length = {self.width_over_car_length!r}")


class CarSliding(ValidationCase):
    name = "car_sliding"
    dim = 3
    description = ("3D Yaris-like car side-on to a quickening current at three depths: the velocity at which it "
                   "slides, against UFD-stability")
    not_one_run = ("car_sliding is one run per depth, not one run: fsi validate car_sliding runs them all "
                   "(--adapter picks the backend)")

    #: no artificial viscosity between the water and the walls: at four particles deep
    #: DBC's viscous floor brakes the current from 1.33 to 0.61 m/s (full scale) in 0.12 s
    #: (lab), where a real current over a road keeps its speed (a thin turbulent boundary layer)
    SCHEME_DEFAULTS = {"wall_viscosity_factor": 0.0}

    def __init__(self, config: CarSlidingConfig = CarSlidingConfig(), **scheme):
        self.config = config
        self.scheme = {**self.SCHEME_DEFAULTS, **scheme}

    def default_dp(self) -> float:
        # two particles in the ground clearance, as car_flotation
        return 0.5 * self.config.car.ground_clearance_m / self.config.scale

    def end_time_s(self) -> float:
        return self.config.hold_s + self.config.ramp_s

    # -- geometry (lab metres) ------------------------------------------------------
    def _channel(self):
        """(length, width) of the fluid's channel between the open planes, and
        the car's footprint (x from, x to, y from, y to)."""
        c = self.config
        car_across, car_along = c.car.width_m / c.scale, c.car.length_m / c.scale
        length = c.approach_m + car_across + c.wake_m
        width = c.width_over_car_length * car_along
        y0 = 0.5 * (width - car_along)
        return length, width, (c.approach_m, c.approach_m + car_across, y0, y0 + car_along)

    def reference_velocity_m_s(self, depth_full_m: float) -> float:
        """[m/s] lab: the UFD-stability sliding velocity at that depth."""
        return ufd_sliding_velocity_m_s(depth_full_m) / math.sqrt(self.config.scale)

    def inflow(self, depth_full_m: float):
        """U(t) [m/s] lab for that depth."""
        c = self.config
        reference = self.reference_velocity_m_s(depth_full_m)

        def velocity(time_s: float) -> float:
            ramp = min(max((time_s - c.hold_s) / c.ramp_s, 0.0), 1.0)
            return reference * (c.start_fraction + (c.end_fraction - c.start_fraction) * ramp)

        return velocity

    def build(self, dp: float) -> Case:
        """The shallowest depth's run, the fastest (what fsi advise and fsi study check a spacing on)."""
        return self.build_depth(dp, min(self.config.depths_full_m))

    def build_depth(self, dp: float, depth_full_m: float) -> Case:
        c = self.config
        depth = depth_full_m / c.scale
        reference = self.reference_velocity_m_s(depth_full_m)
        if not math.isfinite(reference):
            raise ConfigError(f"car_sliding: UFD-stability has no sliding velocity at {depth_full_m} m")
        fastest = c.end_fraction * reference + math.sqrt(GRAVITY_M_S2 * depth)
        parameters = case_parameters(self.scheme, dim=3, particle_spacing_m=dp,
                                     sound_speed_m_s=c.sound_speed_over_flow * fastest,
                                     artificial_viscosity_alpha=c.viscosity_alpha)
        builder = CaseBuilder(parameters)
        length, width, (car_x0, car_x1, car_y0, _) = self._channel()
        layers, buffer = parameters.wall_layers, thinnest_buffer_m(parameters)
        top = 2.5 * depth                                   # room for the bow wave over the walls' fluid
        wall = layers * dp
        # the floor runs a buffer past both open planes, so that their bottom rows see a full floor
        builder.add_boundary_block((-2 * buffer, -wall, -wall), (length + 2 * buffer, width + wall, 0))
        builder.add_boundary_block((-2 * buffer, -wall, 0), (length + 2 * buffer, 0, top))
        builder.add_boundary_block((-2 * buffer, width, 0), (length + 2 * buffer, width + wall, top))
        builder.add_inlet((-buffer, 0, 0), (0, width, top), "+x", velocity_m_s=self.inflow(depth_full_m),
                          depth_m=depth)
        builder.add_outlet((length, 0, 0), (length + buffer, width, top), "+x", depth_m=depth)
        builder.add_fluid_block((0, 0, 0), (length, width, depth))
        # side-on: the car's length across the channel, its rear bumper at y = car_y0
        add_car(builder, "car", c.car, rear_x_m=0.5 * (car_x0 + car_x1), centre_y_m=car_y0, yaw_deg=90.0,
                scale=c.scale, held_until_s=c.hold_s)
        case = builder.build(f"{self.name}_{depth_full_m:g}m")
        state = case.state
        state.velocity[state.fluid, 0] = self.inflow(depth_full_m)(0.0)      # the channel already flowing
        state.velocity_previous[:] = state.velocity
        return case

    # -- one run --------------------------------------------------------------------
    def recorder(self, case: Case) -> Recorder:
        c = self.config
        _, _, (_, _, car_y0, car_y1) = self._channel()
        # the approach: halfway from the inlet to the car, over the middle half of the car's length
        gauge_x = 0.5 * c.approach_m
        quarter = 0.25 * (car_y1 - car_y0)
        gauges = SurfaceGauges("approach", [(gauge_x, car_y0 + quarter), (gauge_x, car_y1 - quarter)], 0.0,
                               case.parameters.particle_spacing_m * 40)
        box_x = (0.25 * c.approach_m, 0.75 * c.approach_m)
        box_y = (car_y0 + quarter, car_y1 - quarter)

        def measure(simulation):
            state = simulation.state
            cells = CellList.build(state.position, simulation.parameters.support_radius_m)
            approach_depth = gauges.sample(simulation, cells)["depth_m"]
            fluid = state.fluid
            x, y = state.position[fluid, 0], state.position[fluid, 1]
            inside = (x >= box_x[0]) & (x <= box_x[1]) & (y >= box_y[0]) & (y <= box_y[1])
            velocity = float(state.velocity[fluid][inside, 0].mean()) if inside.any() else float("nan")
            body = simulation.coupling.states[0]
            return {"approach_depth_m": float(np.mean(approach_depth)), "approach_velocity_m_s": velocity,
                    "car_x_m": float(body.position_m[0]), "car_y_m": float(body.position_m[1]),
                    "car_z_m": float(body.position_m[2]),
                    "fluid_force_x_n": float(simulation.coupling.last_forces[0, 0]),
                    "fluid_force_z_n": float(simulation.coupling.last_forces[0, 2]
                                             + simulation.coupling.last_contact_forces[0, 2])}

        return Recorder(measure, interval_s=0.01)

    def moved_full_m(self, recorder) -> np.ndarray:
        """(T,) m, full scale: how far the car's centre has moved in the plane at each sample."""
        return np.hypot(recorder.column("car_x_m") - recorder.column("car_x_m")[0],
                        recorder.column("car_y_m") - recorder.column("car_y_m")[0]) * self.config.scale

    def onset(self, recorder) -> dict:
        """The sliding onset of one run, full scale: velocity, depth, time
        (NaN where the car never slid), and the fastest approach velocity
        it stood in before."""
        c = self.config
        t = recorder.column("time_s")
        moved = self.moved_full_m(recorder)
        velocity = recorder.column("approach_velocity_m_s") * math.sqrt(c.scale)
        depth = recorder.column("approach_depth_m") * c.scale
        slid = np.flatnonzero(moved >= c.slid_full_m)
        released = t >= c.hold_s
        if len(slid):
            k = int(slid[0])
            # the mean over the 0.05 s (lab) before: the approach velocity is a noisy SPH mean
            window = (t > t[k] - 0.05) & (t <= t[k])
            return {"slid": True, "velocity_m_s": float(np.nanmean(velocity[window])),
                    "depth_m": float(np.nanmean(depth[window])), "time_s": float(t[k]),
                    "held_velocity_m_s": float(np.nanmax(velocity[released & (t <= t[k])], initial=np.nan))}
        return {"slid": False, "velocity_m_s": float("nan"), "depth_m": float(np.nanmean(depth[released])),
                "time_s": float("nan"), "held_velocity_m_s": float(np.nanmax(velocity[released]))}

    def judge_onsets(self, onsets: list[tuple[float, dict]]) -> dict:
        """The case's metrics from each depth's onset (depth [m] full scale,
        onset as `onset` gives it): sliding_velocity_error the worst depth's,
        NaN where a car never slid."""
        metrics, errors = {}, []
        for depth_full, onset in onsets:
            key = f"{depth_full:g}m"
            reference_depth = onset["depth_m"] if math.isfinite(onset["depth_m"]) else depth_full
            reference = ufd_sliding_velocity_m_s(reference_depth)
            # a car that never slid has no sliding velocity: no error, and the case fails
            error = abs(onset["velocity_m_s"] - reference) / reference if onset["slid"] else math.nan
            errors.append(error)
            metrics.update({f"sliding_velocity_full_m_s_{key}": onset["velocity_m_s"],
                            f"approach_depth_full_m_{key}": onset["depth_m"],
                            f"ufd_sliding_velocity_m_s_{key}": reference,
                            f"sliding_velocity_error_{key}": error,
                            f"slid_{key}": onset["slid"], f"slid_at_s_{key}": onset["time_s"],
                            f"fastest_withstood_full_m_s_{key}": onset["held_velocity_m_s"]})
        worst = max(errors) if errors and all(math.isfinite(e) for e in errors) else math.nan
        return {"sliding_velocity_error": worst, **metrics}

    def run(self, dp=None, end_time_s=None, progress=False, plot_path=None, adapter=None) -> RunResult:
        c = self.config
        dp = dp if dp is not None else self.default_dp()
        runs = []
        for depth_full in c.depths_full_m:
            case = self.build_depth(dp, depth_full)
            recorder = self.recorder(case)
            scene = Scene(name=case.name, case=case, config=c, end_time_s=end_time_s or self.end_time_s(),
                          output_interval_s=None, sample_interval_s=math.inf, guards=GuardLimits(),
                          recorder=recorder)
            runs.append((depth_full, case, recorder, run_scene(scene, adapter=adapter, progress=progress)))
        metrics = self.judge_onsets([(depth_full, self.onset(recorder)) for depth_full, _, recorder, _ in runs])
        worst = metrics["sliding_velocity_error"]
        summaries = [run[3] for run in runs]
        status = "completed" if all(s.status == "completed" for s in summaries) else \
            "; ".join(s.status for s in summaries if s.status != "completed")
        if plot_path is not None:
            self.plot_runs(runs, Path(plot_path))
        return RunResult(
            name=self.name, dp=dp, dim=3, particles=max(s.particles for s in summaries),
            steps=sum(s.steps for s in summaries), sim_time_s=end_time_s or self.end_time_s(),
            wall_s=sum(s.wall_s for s in summaries), metrics=metrics,
            removed_fluid=sum(s.removed_fluid for s in summaries), leaked_fluid=sum(s.leaked_fluid for s in summaries),
            reference={"sliding_velocity_error": f"<= {TOLERANCE} (the worst depth; against UFD-stability's Yaris "
                                                 "limit at the approach depth; NaN where a car never slid)"},
            passed=status == "completed" and bool(worst <= TOLERANCE), status=status,
            notes={"adapter": adapter or "builtin", "depths_full_m": list(c.depths_full_m),
                   "particles": [s.particles for s in summaries], "wall_s": [s.wall_s for s in summaries]})

    def plot_runs(self, runs, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        c = self.config
        figure, axis = plt.subplots(figsize=(7, 4))
        for (depth_full, case, recorder, _), colour in zip(runs, ("C0", "C1", "C2", "C3", "C4")):
            t = recorder.column("time_s")
            released = t >= c.hold_s
            velocity = recorder.column("approach_velocity_m_s")[released] * math.sqrt(c.scale)
            moved = self.moved_full_m(recorder)[released]
            axis.plot(velocity, moved, color=colour, label=f"h = {depth_full:g} m")
            if math.isfinite(depth_full):
                axis.axvline(ufd_sliding_velocity_m_s(depth_full), color=colour, ls="--", lw=0.8)
        axis.axhline(c.slid_full_m, color="k", lw=0.6)
        axis.set(xlabel="approach velocity [m/s], full scale", ylabel="car's displacement [m], full scale",
                 yscale="symlog", title=f"car sliding, 1:{c.scale:g}, dp = {runs[0][1].parameters.particle_spacing_m * 1e3:.2f} mm"
                                        " (dashed: UFD-stability)")
        axis.legend()
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)

    def plot(self, case, recorder, path: Path) -> None:
        self.plot_runs([(float("nan"), case, recorder, None)], path)     # one run: its depth is not known here
