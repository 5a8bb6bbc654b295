"""Plane Poiseuille flow between two plates, the classic SPH test of a
viscous term (Morris, Fox & Zhu 1997, J. Comput. Phys. 136:214-226, Sec. 4.1
and Fig. 2): a channel of width L, periodic along x (fsi.sph.periodic), driven
from rest by a body force F along x, with the laminar viscosity nu0 of
fsi.sph.terms.laminar. Its steady state is

    u(z) = F / (2 nu0) z (L - z),   u_max = F L^2 / (8 nu0),

reached after a few L^2 / (pi^2 nu0) (the slowest mode decays as
exp(-pi^2 nu0 t / L^2): 5e-5 of its start at t = L^2 / nu0). Morris's values:
L = 1 mm, nu0 = 1e-6 m^2/s, F = 1e-4 m/s^2, u_max = 1.25e-5 m/s (Re = 0.0125).

The walls are mDBC with no slip (fsi.sph.terms.mdbc): DBC's zero-velocity
wall particles put the no-slip point about dp/2 into the wall, and the
channel then runs 11 % fast at 20 particles across. The symplectic
integrator, because Verlet's leapfrog amplifies a diffusion mode
(fsi.sph.timestep).

profile_error: the relative L2 norm of u - u_exact over the fluid particles
at the end of the run (the mean over the last samples of the judge window),
sqrt(sum (u - u_exact)^2 / sum u_exact^2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fsi.build.case import Case, CaseBuilder
from fsi.run.scene import RunRecord, Verdict
from fsi.validation.common import Recorder, ValidationCase, case_parameters

#: acceptance on the relative L2 error of the steady profile
PROFILE_TOLERANCE = 0.02


@dataclass(frozen=True)
class PoiseuilleConfig:
    channel_width_m: float = 1e-3               # L, between the wall surfaces
    viscosity_m2_s: float = 1e-6                # nu0
    body_force_m_s2: float = 1e-4               # F, along x
    period_particles: int = 20                  # the periodic length, in dp
    end_time_s: float = 1.0                     # L^2 / nu0: the start's slowest mode down to 5e-5
    judge_window_s: float = 0.1
    #: c0 in units of u_max: Morris et al. take c0 so that the density varies by
    #: ~1e-4; at 100 u_max the flow's Mach number is 0.01
    sound_speed_over_peak: float = 100.0

    @property
    def peak_velocity_m_s(self) -> float:
        return self.body_force_m_s2 * self.channel_width_m ** 2 / (8.0 * self.viscosity_m2_s)


class Poiseuille2D(ValidationCase):
    name = "poiseuille2d"
    dims = (2,)
    description = "periodic plane Poiseuille channel (Morris et al. 1997): laminar viscosity and no-slip walls"
    SCHEME_DEFAULTS = {"wall_treatment": "mdbc", "mdbc_slip": "no_slip", "integrator": "symplectic",
                       "artificial_viscosity_alpha": 0.0}

    def __init__(self, config: PoiseuilleConfig = PoiseuilleConfig(), **scheme):
        self.config = config
        self.scheme = {**self.SCHEME_DEFAULTS, **scheme}

    def default_dp(self) -> float:
        # 20 across: profile_error 0.010 (docs/validation.md); 10 across: 0.03
        return self.config.channel_width_m / 20

    def end_time_s(self) -> float:
        return self.config.end_time_s

    def build(self, dp: float) -> Case:
        c = self.config
        parameters = case_parameters(
            self.scheme, dim=2, particle_spacing_m=dp,
            sound_speed_m_s=c.sound_speed_over_peak * c.peak_velocity_m_s,
            laminar_viscosity_m2_s=c.viscosity_m2_s, gravity_m_s2=(c.body_force_m_s2, 0.0, 0.0))
        length = c.period_particles * dp
        width = c.channel_width_m
        layers = parameters.wall_layers
        builder = CaseBuilder(parameters)
        builder.add_periodic("x", 0.0, length)
        builder.add_fluid_block((0.0, 0.0, 0.0), (length, 0.0, width))
        builder.add_boundary_block((0.0, 0.0, -layers * dp), (length, 0.0, 0.0))
        builder.add_boundary_block((0.0, 0.0, width), (length, 0.0, width + layers * dp))
        return builder.build(self.name, hydrostatic=False)

    def exact_velocity(self, z: np.ndarray) -> np.ndarray:
        c = self.config
        z = np.clip(z, 0.0, c.channel_width_m)
        return c.body_force_m_s2 / (2.0 * c.viscosity_m2_s) * z * (c.channel_width_m - z)

    def recorder(self, case: Case) -> Recorder:
        peak = self.config.peak_velocity_m_s

        def measure(simulation):
            state = simulation.state
            fluid = state.fluid
            u = state.velocity[fluid, 0].astype(np.float64)
            exact = self.exact_velocity(state.position[fluid, 2])
            recorder.final_state = (state.position[fluid, 2].copy(), u)      # the profile for the plot
            return {"profile_error": math.sqrt(float(np.sum((u - exact) ** 2) / np.sum(exact ** 2))),
                    "peak_velocity_ratio": float(u.max() / peak),
                    "vertical_speed_ratio": float(np.abs(state.velocity[fluid, 2]).max() / peak)}

        recorder = Recorder(measure, interval_s=0.02)
        return recorder

    def judge(self, record: RunRecord) -> Verdict:
        recorder, summary = record.recorder, record.summary
        t = recorder.column("time_s")
        window = t >= t[-1] - self.config.judge_window_s
        metrics = {"profile_error": float(np.mean(recorder.column("profile_error")[window])),
                   "peak_velocity_ratio": float(np.mean(recorder.column("peak_velocity_ratio")[window])),
                   "vertical_speed_ratio": float(recorder.column("vertical_speed_ratio")[window].max()),
                   "lost_fluid": int(summary.removed_fluid + summary.excluded_fluid)}
        reference = {"profile_error": f"<= {PROFILE_TOLERANCE} (relative L2 against u = F z (L - z) / (2 nu))",
                     "peak_velocity_ratio": "1 (u_max = F L^2 / (8 nu))", "lost_fluid": "0"}
        passed = (metrics["profile_error"] <= PROFILE_TOLERANCE and metrics["lost_fluid"] == 0
                  and summary.sim_time_s >= self.config.end_time_s - 1e-9)
        return Verdict(metrics, reference, passed)

    def plot(self, case, recorder, path: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        figure, (profile, history) = plt.subplots(1, 2, figsize=(10, 4))
        z = np.linspace(0.0, self.config.channel_width_m, 101)
        peak = self.config.peak_velocity_m_s
        profile.plot(self.exact_velocity(z) / peak, z / self.config.channel_width_m, "k-", label="analytic")
        final = getattr(recorder, "final_state", None)
        if final is not None:
            profile.plot(final[1] / peak, final[0] / self.config.channel_width_m, ".", ms=3, label="fsi")
        profile.set(xlabel="u / u_max", ylabel="z / L", title=self.name)
        profile.legend()
        history.semilogy(recorder.column("time_s"), recorder.column("profile_error"))
        history.axhline(PROFILE_TOLERANCE, color="k", ls="--", label=f"acceptance {PROFILE_TOLERANCE}")
        history.set(xlabel="t [s]", ylabel="relative L2 error of u(z)")
        history.legend()
        for axis in (profile, history):
            axis.grid(alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=120)
        plt.close(figure)
