"""Where the method is known to fail (docs/stability.md): each failure is
detected with its own message, and the cure stays stable within a measured
bound. Coarse 2D dam breaks, a few seconds each."""
import math

import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, GuardLimits, RunControl, SPHParameters, dam_break_sound_speed
from fsi.sph.guards import SimulationBlowUp
from fsi.system import Simulation

COLUMN_M = 0.3


def dam_break(layers=None, guards=None, **scheme):
    p = SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=dam_break_sound_speed(COLUMN_M), **scheme)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0, COLUMN_M))
    builder.add_tank((0, 0, 0), (0.8, 0, 0.6), layers=layers)
    return Simulation(builder.build("dam_break"), guards=guards)


def test_no_artificial_viscosity_in_a_dam_break_blows_up_and_alpha_cures_it():
    """alpha = 0: nothing damps the particle disorder after the impact on the
    far wall; particles collide and the density leaves the band (measured:
    step 25857, t = 2.28 s, rho = 0.69 rho0). When it happens is chaotic: the
    same run stopped at 0.76 s before the rates were stored in single
    precision, and at 1.18 s before each pair was taken once, so the run is
    given 4 s. alpha = 0.1 runs 2 s, its density
    within 2 % of rho0 and its fastest particle, in the splash off the far
    wall, below 1.5 x the front speed sqrt(2 g H) (measured 2.55 m/s at 0.8 s
    against 2.43, 0.57 m/s at 2 s)."""
    summary = dam_break(artificial_viscosity_alpha=0.0).run(RunControl(end_time_s=4.0))
    assert summary.status == "blow-up"
    assert "density out of band" in summary.blow_up
    cured = dam_break(artificial_viscosity_alpha=0.1)
    for end in (0.8, 2.0):
        assert cured.run(RunControl(end_time_s=end)).status == "completed"
        speed = np.linalg.norm(cured.state.velocity[cured.state.fluid], axis=1)
        assert speed.max() < 1.5 * math.sqrt(2 * 9.81 * COLUMN_M)
        density = cured.state.density[cured.state.fluid] / 1000.0
        assert np.all(np.abs(density - 1) < 0.02)


def test_walls_thinner_than_the_kernel_support_leak_and_full_walls_do_not():
    """One layer of wall particles where the support needs three: the
    impact on the far wall pushes fluid into it (measured 3 particles by
    0.5 s), counted as leaked; with the default ceil(2h / dp) layers, none."""
    thin = dam_break(layers=1)
    thin.run(RunControl(end_time_s=0.5))
    assert thin.leaked_fluid > 0
    full = dam_break()
    assert full.parameters.wall_layers == 3
    full.run(RunControl(end_time_s=0.5))
    assert full.leaked_fluid == 0 and full.removed_fluid == 0


def test_a_particle_squeezed_out_of_the_density_band_ends_the_run_or_is_excluded_and_counted():
    """A violent impact can squeeze a particle out of the band (car_park's
    wake). By default that ends the run naming the cause; a scene that allows
    a small share (as DualSPHysics does) drops it and counts it."""
    strict = dam_break()
    strict.step()
    victim = np.flatnonzero(strict.state.fluid)[0]
    strict.state.density[victim] = strict.state.density_previous[victim] = 1400.0   # both Verlet levels
    with pytest.raises(SimulationBlowUp, match="density out of band"):
        strict.step()
    tolerant = dam_break(guards=GuardLimits(excluded_fluid_fraction=0.05))
    tolerant.step()
    fluid = int(tolerant.state.fluid.sum())
    victim = np.flatnonzero(tolerant.state.fluid)[0]
    identity = tolerant.state.identity[victim]
    tolerant.state.density[victim] = tolerant.state.density_previous[victim] = 1400.0
    tolerant.step()
    assert tolerant.excluded_fluid == 1 and int(tolerant.state.fluid.sum()) == fluid - 1
    assert identity in tolerant.excluded_log[0]["identity"]


def _nearest_neighbour_spacing(simulation):
    """(min, median) over fluid particles of the distance to the nearest other particle, in dp."""
    from scipy.spatial import cKDTree
    points = simulation.state.position[simulation.state.fluid][:, [0, 2]]
    distance, _ = cKDTree(points).query(points, k=2)
    dp = simulation.parameters.particle_spacing_m
    return distance[:, 1].min() / dp, float(np.median(distance[:, 1])) / dp


def _block_under_tension(tensile_correction: bool, kernel: str = "cubic"):
    """A free 2D block of water with no gravity, started at rho = 0.9 rho0
    (P = -0.52 B, a uniform tension), its lattice jittered by 5 % of dp."""
    p = SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=10.0, gravity_m_s2=(0.0, 0.0, 0.0),
                      kernel=kernel, tensile_correction=tensile_correction, shepard_every_steps=0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0, 0.3)).build("tension")
    jitter = np.random.default_rng(1).uniform(-0.05, 0.05, (case.state.count, 2)) * p.particle_spacing_m
    case.state.position[:, [0, 2]] += jitter
    case.state.density[:] = case.state.density_previous[:] = 0.9 * p.reference_density_kg_m3
    simulation = Simulation(case, guards=GuardLimits(density_band=(0.5, 1.5)))
    assert simulation.run(RunControl(end_time_s=0.4)).status == "completed"
    return simulation


def test_tensile_instability_clumps_the_cubic_spline_and_the_correction_cures_it():
    """Under tension the cubic spline's gradient pulls neighbours into pairs:
    without Monaghan's correction the closest particles end 0.07 dp apart
    (measured at 0.4 s; median nearest spacing 0.70 dp); with it, 0.70 dp
    (median 0.89 dp), the lattice kept."""
    clumped_min, clumped_median = _nearest_neighbour_spacing(_block_under_tension(False))
    cured_min, cured_median = _nearest_neighbour_spacing(_block_under_tension(True))
    assert clumped_min < 0.2 and clumped_median < 0.8
    assert cured_min > 0.5 and cured_median > 0.85


def test_pressure_noise_without_shepard_or_diffusion_is_the_largest():
    """Still water, coarse (dp = 0.05 m, 2 s): the pressure error
    RMS(p - rho0 g (H - z)) / (rho0 g H) is 0.0116 with neither Shepard nor
    diffusion, 0.0098 with Shepard every 30 steps (the default), 0.0079 with
    Fourtakas diffusion (measured)."""
    from fsi.validation import get_case

    def error(**scheme):
        result = get_case("hydrostatic2d", **scheme).run(dp=0.05, end_time_s=2.0)
        assert result.status == "completed"
        return result.metrics["pressure_error"]
    bare = error(shepard_every_steps=0)
    assert error() < 0.95 * bare
    assert error(density_diffusion="fourtakas") < 0.8 * bare


def test_a_body_lighter_than_the_resolution_can_float_is_warned_about():
    """floating_box2d (box 0.1 m high, dp = 0.01 m): at 500 kg/m^3 the draft is
    5 dp (draft error 0.002, measured); at 20 kg/m^3 it would be 0.2 dp, and
    the measured draft error is 3.3 (the box sits on the surface particles).
    The preflight names that before the run."""
    import warnings

    from fsi.build.preflight import ResolutionWarning, check_case
    from fsi.validation.floating_box2d import FloatingBox2D, FloatingBox2DConfig

    light = FloatingBox2D(FloatingBox2DConfig(box_density_kg_m3=20.0))
    with pytest.warns(ResolutionWarning, match=r"draft of about 0\.002 m, less than dp = 0\.01 m"):
        check_case(light.build(light.default_dp()))
    usual = FloatingBox2D()
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResolutionWarning)
        check_case(usual.build(usual.default_dp()))


def test_strong_density_diffusion_is_refused_with_verlet_and_runs_with_the_symplectic_scheme():
    """Leapfrog amplifies a diffusion term: the Verlet scheme with delta-SPH at
    delta = 0.5 blows up within a few dozen steps of this dam break (measured:
    the default 2D dam break stopped at step 28 at delta = 0.5, step 232 at
    0.2, t = 0.29-0.49 s at 0.15), so SPHParameters refuses delta > 0.1 with
    Verlet. The symplectic scheme (a midpoint rule for the diffusion) runs the
    same delta through the impact on the far wall."""
    with pytest.raises(ConfigError, match="unstable with the Verlet scheme"):
        SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=20.0,
                      density_diffusion="molteni", density_diffusion_delta=0.5)
    unguarded = dam_break(density_diffusion="molteni", density_diffusion_delta=0.1)
    object.__setattr__(unguarded.parameters, "density_diffusion_delta", 0.5)   # past the check, as it was
    unguarded.fluid_rates = type(unguarded.fluid_rates)(unguarded.parameters)
    summary = unguarded.run(RunControl(end_time_s=0.3))
    assert summary.status == "blow-up" and "density out of band" in summary.blow_up
    cured = dam_break(density_diffusion="molteni", density_diffusion_delta=0.5, integrator="symplectic")
    assert cured.run(RunControl(end_time_s=0.8)).status == "completed"
    density = cured.state.density[cured.state.fluid] / 1000.0
    assert np.all(np.abs(density - 1) < 0.03)

