"""A 3D car in water that rises slowly until it floats: the depth at which
its wheels leave the floor, against the Toyota Yaris's 0.58 m (full scale).

Set-up (lab scale 1:20, Froude similarity): the parametric Yaris
(fsi.build.vehicles.TOYOTA_YARIS: 3.75 x 1.695 x 1.53 m, 1,050 kg, ground
clearance 0.15 m) parked in the middle of a flat floor 4 cm (0.8 m full
scale) clear of it all round, between two side walls; two inlets
(fsi.sph.open_boundary), one at each end, feed water in at a slow, even rate,
so that the level rises from 0.3 m to about 0.85 m (full scale) over
rise_time_s with no net current past the car. Its interior floods as the
effective-volume model says (fsi.bodies.flooding; fill time 0: the inside
level is the outside one, as in a slow rise); it meets the floor by the
backend's contact on its tyres (tyre-floor friction 0.3).

Measured, every sample: the water level on four lines in the corners of the
floor, clear of the car (fsi.run.measurements.SurfaceGauges, their mean),
and the car's centre of mass.

flotation_depth_full_m: the level (full scale: x scale) when the car's
wheels leave the floor, its lift first past lift_threshold_full_m while the
water rises. flotation_depth_error = |flotation_depth_full - 0.58| / 0.58
(<= 0.10). floating_draft_full_m (reported): level - lift, the median over
the samples after its lift passes a quarter of the ground clearance while
the water still rises; a car that keeps up with the water keeps the draft it
floated at.

References: 0.5796 m, UFD-stability's flotation limit state of the Yaris
(Bayon, Valero & Franca 2023; a model's output, in
ufd_stability_model_car_limit_states.csv); full-scale tow-tank tests of a
1,050 kg Yaris floated it at about 0.60 m (Smith et al. 2017, WRL TR
2017/07, in vehicle_flood_stability_criteria.csv). The car's displaced
fraction is set from the first (fsi.build.vehicles): the case checks that
SPH buoyancy on a 3D hull, the flooding term and the contact deliver the
depth the specification gives; it does not test the effective-volume model
itself (the model's generic car, fV2 = 0.5, floats at 0.47 m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.build.open_boundaries import thinnest_buffer_m
from fsi.build.vehicles import TOYOTA_YARIS, CarSpecification, add_car
from fsi.run.measurements import SurfaceGauges
from fsi.run.scene import RunRecord, Verdict
from fsi.sph.neighbors import CellList
from fsi.validation.common import Recorder, ValidationCase, case_parameters

#: UFD-stability's flotation limit state of the Yaris [m], full scale
REFERENCE_FLOTATION_DEPTH_M = 0.58
TOLERANCE = 0.10


@dataclass(frozen=True)
class CarFlotationConfig:
    car: CarSpecification = TOYOTA_YARIS
    scale: float = 20.0                       # full size / lab size [-]
    clearance_m: float = 0.04                 # floor around the car [m], lab
    start_depth_full_m: float = 0.3           # [m], full scale
    end_depth_full_m: float = 0.85            # what the inflow's volume raises the level to, about [m]
    rise_time_s: float = 3.0                  # [s] lab: 13 s full scale, 10 times the car's heave period
    end_time_s: float = 3.2                   # [s] lab
    inflow_ramp_s: float = 0.2                # the inlets' velocity rises from 0 over this [s]
    viscosity_alpha: float = 0.1
    #: [m] full scale: lifted this far, its wheels have left the floor: 1/30 of the ground clearance,
    #: 70 times the 7e-5 m its centre moves while it stands on the floor (dp 3.75 mm)
    lift_threshold_full_m: float = 0.005
    lift_fraction_of_clearance: float = 0.25  # lifted by this x its ground clearance: floating (its draft)


class CarFlotation(ValidationCase):
    name = "car_flotation"
    dim = 3
    description = "3D Yaris-like car in slowly rising water: the depth at which it floats, against 0.58 m full scale"

    def __init__(self, config: CarFlotationConfig = CarFlotationConfig(), **scheme):
        self.config = config
        self.scheme = scheme

    def default_dp(self) -> float:
        # two particles in the ground clearance (0.15 m / 20 = 7.5 mm): with one,
        # no water gets under the car and the underfloor's lift is lost
        return 0.5 * self.config.car.ground_clearance_m / self.config.scale

    def _tank(self):
        c = self.config
        length = c.car.length_m / c.scale + 2 * c.clearance_m
        width = c.car.width_m / c.scale + 2 * c.clearance_m
        return length, width

    def build(self, dp: float) -> Case:
        c = self.config
        end_depth = c.end_depth_full_m / c.scale
        parameters = case_parameters(self.scheme, dim=3, particle_spacing_m=dp,
                                     sound_speed_m_s=10 * math.sqrt(2 * 9.81 * end_depth),
                                     artificial_viscosity_alpha=c.viscosity_alpha)
        builder = CaseBuilder(parameters)
        length, width = self._tank()
        layers, buffer = parameters.wall_layers, thinnest_buffer_m(parameters)
        height = end_depth + c.car.height_m / c.scale
        builder.add_boundary_block((-buffer, -layers * dp, -layers * dp), (length + buffer, width + layers * dp, 0))
        builder.add_boundary_block((-buffer, -layers * dp, 0), (length + buffer, 0, height))
        builder.add_boundary_block((-buffer, width, 0), (length + buffer, width + layers * dp, height))
        start = max(round(c.start_depth_full_m / c.scale / dp), 1) * dp
        # the volume to raise the level over the floor less the car's plan
        free_area = length * width - 0.9 * c.car.length_m * c.car.width_m / c.scale ** 2
        velocity = (end_depth - start) / c.rise_time_s * free_area / (2 * width * 0.5 * (start + end_depth))

        def inflow(time_s: float) -> float:
            return velocity * min(time_s / c.inflow_ramp_s, 1.0) if time_s < c.rise_time_s else 0.0

        builder.add_inlet((-buffer, 0, 0), (0, width, height), "+x", velocity_m_s=inflow)
        builder.add_inlet((length, 0, 0), (length + buffer, width, height), "-x", velocity_m_s=inflow)
        builder.add_fluid_block((0, 0, 0), (length, width, start))
        add_car(builder, "car", c.car, rear_x_m=c.clearance_m, centre_y_m=0.5 * width, scale=c.scale)
        return builder.build(self.name)

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def recorder(self, case: Case) -> Recorder:
        c = self.config
        length, width = self._tank()
        inset = 0.5 * c.clearance_m
        corners = [(x, y) for x in (inset, length - inset) for y in (inset, width - inset)]
        gauges = SurfaceGauges("level", corners, 0.0, c.end_depth_full_m / c.scale * 2)

        def measure(simulation):
            cells = CellList.build(simulation.state.position, simulation.parameters.support_radius_m)
            level = gauges.sample(simulation, cells)["depth_m"]
            body = simulation.coupling.states[0]
            return {"level_m": float(np.mean(level)), "car_z_m": float(body.position_m[2]),
                    "car_x_m": float(body.position_m[0]), "car_y_m": float(body.position_m[1]),
                    "fluid_force_z_n": float(simulation.coupling.last_forces[0, 2]),
                    "wall_pressure_force_z_n": float(simulation.coupling.last_contact_forces[0, 2]),
                    "flooding_force_z_n": float(simulation.coupling.last_flooding_forces[0, 2])}

        return Recorder(measure, interval_s=0.01)

    def judge(self, record: RunRecord) -> Verdict:
        c = self.config
        recorder = record.recorder
        t = recorder.column("time_s")
        level = recorder.column("level_m")
        rise = recorder.column("car_z_m") - recorder.column("car_z_m")[0]
        rising = t <= c.rise_time_s
        off = (rise * c.scale > c.lift_threshold_full_m) & rising
        depth = float(level[np.argmax(off)]) * c.scale if off.any() else float("nan")
        floating = (rise > c.lift_fraction_of_clearance * c.car.ground_clearance_m / c.scale) & rising
        if floating.any():
            draft = float(np.median((level - rise)[floating])) * c.scale
            level_floating = float(level[np.argmax(floating)]) * c.scale
        else:
            draft = level_floating = float("nan")
        error = abs(depth - REFERENCE_FLOTATION_DEPTH_M) / REFERENCE_FLOTATION_DEPTH_M
        drift = math.hypot(recorder.column("car_x_m")[-1] - recorder.column("car_x_m")[0],
                           recorder.column("car_y_m")[-1] - recorder.column("car_y_m")[0]) * c.scale
        metrics = {"flotation_depth_error": error, "flotation_depth_full_m": depth,
                   "lifted_at_s": float(t[np.argmax(off)]) if off.any() else float("nan"),
                   "floating_draft_full_m": draft, "level_floating_full_m": level_floating,
                   "highest_level_full_m": float(np.max(level)) * c.scale, "drift_full_m": drift,
                   "model_generic_flotation_depth_m": replace(c.car, flotation_depth_m=None).model_flotation_depth_m()}
        reference = {"flotation_depth_error": f"<= {TOLERANCE}",
                     "flotation_depth_full_m": f"{REFERENCE_FLOTATION_DEPTH_M} (UFD-stability, Yaris; full-scale "
                                               "tests: about 0.60)",
                     "floating_draft_full_m": "reported: the draft once lifted a quarter of its clearance, 0.58 "
                                              "for a car that keeps up with the water",
                     "model_generic_flotation_depth_m": "the effective-volume model with its generic fV2 = 0.5, "
                                                        "reported only"}
        return Verdict(metrics, reference, bool(error <= TOLERANCE))

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        c = self.config
        t = recorder.column("time_s")
        level = recorder.column("level_m") * c.scale
        rise = (recorder.column("car_z_m") - recorder.column("car_z_m")[0]) * c.scale
        figure, axis = plt.subplots(figsize=(7, 4))
        axis.plot(t, level, label="water level")
        axis.plot(t, rise, label="car's lift off the floor")
        axis.plot(t, level - rise, label="draft (level - lift)")
        axis.axhline(REFERENCE_FLOTATION_DEPTH_M, color="k", ls="--", label="flotation depth 0.58 m (UFD-stability)")
        off = (rise > c.lift_threshold_full_m) & (t <= c.rise_time_s)
        if off.any():
            axis.axvline(t[np.argmax(off)], color="0.5", lw=0.8,
                         label=f"wheels off the floor (lift > {c.lift_threshold_full_m:g} m)")
        axis.set(xlabel="t [s], lab", ylabel="[m], full scale",
                 title=f"car flotation, 1:{c.scale:g}, dp = {case.parameters.particle_spacing_m * 1e3:.2f} mm")
        axis.legend(loc="upper left", fontsize=8)
        axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
