"""A run that goes wrong stops with a message naming the cause; fluid that
leaves the domain is removed and counted."""
import h5py
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import DomainBounds, GuardLimits, RunControl, SPHParameters
from fsi.sph.guards import SimulationBlowUp
from fsi.run.io import RunWriter
from fsi.system import Simulation


def column_case(**changes):
    options = dict(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    options.update(changes)
    p = SPHParameters(**options)
    builder = CaseBuilder(p)
    builder.add_fluid_block((0, 0, 0), (0.2, 0, 0.4))
    builder.add_tank((0, 0, 0), (0.8, 0, 0.6))
    return builder.build("column")


def run_until_stopped(simulation, end=1.0):
    with pytest.raises(SimulationBlowUp) as caught:
        while simulation.time_s < end:
            simulation.step()
    return caught.value


def test_too_slow_sound_speed_is_reported_as_density_out_of_band():
    # c0 = 3 m/s against a flow of ~2.5 m/s: the fluid compresses far beyond 1 %
    # check_inputs=False: fsi.build.preflight refuses this case up front; here the
    # runtime guard that catches it in a case built around the checks is tested
    simulation = Simulation(column_case(sound_speed_m_s=3.0), check_inputs=False)
    error = run_until_stopped(simulation)
    assert "density out of band" in error.cause
    # it names the particle and where it is, so that the last frame shows where to look
    state, rho0 = simulation.state, simulation.parameters.reference_density_kg_m3
    fluid = np.flatnonzero(state.kind == 0)
    ratio = state.density[fluid] / rho0
    # the lowest density when it is below the band (0.7), else the highest
    worst = fluid[np.argmin(ratio)] if ratio.min() < 0.7 else fluid[np.argmax(ratio)]
    assert f"particle {state.identity[worst]} at x, y, z = {state.position[worst, 0]:.4g}," in error.cause
    assert error.step > 0 and error.time_s > 0
    assert f"step {error.step}" in str(error)


def test_time_step_above_cfl_limit_blows_up_with_a_named_cause():
    # dt fixed at 20x the CFL step: forces explode within a few steps
    error = run_until_stopped(Simulation(column_case(fixed_time_step_s=2e-3)))
    assert ("density out of band" in error.cause) or ("non-finite" in error.cause)


def test_time_step_collapse_is_detected():
    simulation = Simulation(column_case(), guards=GuardLimits(min_time_step_s=1.0))
    error = run_until_stopped(simulation)
    assert "time step collapsed" in error.cause
    assert error.step == 0


def test_fluid_leaving_the_domain_is_removed_and_counted():
    case = column_case()
    # a domain that cuts the column's top rows off once it starts moving
    case.domain = DomainBounds((-0.2, -1, -0.2), (1.0, 1, 0.35))
    simulation = Simulation(case, check_inputs=False)   # preflight would refuse fluid this close to the edge
    fluid_before = int(simulation.state.fluid.sum())
    summary = simulation.run(RunControl(end_time_s=0.01))
    fluid_after = int(simulation.state.fluid.sum())
    assert summary.removed_fluid > 0
    assert fluid_before - fluid_after == summary.removed_fluid


def test_blow_up_keeps_the_output_written_so_far(tmp_path):
    case = column_case(sound_speed_m_s=3.0)
    writer = RunWriter(tmp_path / "run.h5", case)
    simulation = Simulation(case, check_inputs=False)   # a case preflight refuses, run to blow up on purpose
    summary = simulation.run(RunControl(end_time_s=1.0, output_interval_s=0.02), writer=writer)
    writer.close(summary)
    assert summary.status == "blow-up"
    with h5py.File(tmp_path / "run.h5") as f:
        assert f.attrs["status"].startswith("blow-up")
        assert "density out of band" in f.attrs["status"]
        assert len(f["frames"]) >= 2
        last = f["frames"][sorted(f["frames"])[-1]]
        assert last["position"].shape == (case.state.count, 3)
        assert np.isfinite(last["position"][...]).all()


@pytest.mark.parametrize("dim", [2, 3])
def test_the_fused_scan_counts_what_the_detailed_checks_find(dim):
    """needs_attention's one pass must see every leak, escape, band exit and
    non-finite value that the detailed checks behind it would act on."""
    from fsi.config import DomainBounds
    from fsi.sph.guards import Container, _scan, container_table
    from fsi.sph.particles import ParticleState

    rng = np.random.default_rng(7)
    n = 4000
    position = rng.uniform(-0.3, 1.3, (n, 3))
    if dim == 2:
        position[:, 1] = 0.0
    density = rng.uniform(600.0, 1400.0, n)
    kind = rng.integers(0, 2, n).astype(np.int8)
    state = ParticleState.from_arrays(position, np.zeros((n, 3)), density, 1.0, kind)
    state.velocity[5, 2] = np.nan
    container = Container(np.zeros(3), np.array([1.0, 1.0, 0.8]), 0.1)
    domain = DomainBounds((-0.2, -0.2, -0.2), (1.2, 1.2, 1.2))
    nonfinite, escaped, out_of_band, leaking = _scan(
        state.position, state.velocity, state.density, state.kind, np.asarray(domain.lower_m),
        np.asarray(domain.upper_m), True, 1000.0, 0.7, 1.3, container_table([container]), 0.005, dim)
    fluid = (state.kind == 0) & np.isfinite(state.velocity).all(axis=1)
    assert nonfinite == 1
    assert escaped == int((domain.outside(state.position) & fluid).sum()) > 0
    ratio = state.density / 1000.0
    assert out_of_band == int((fluid & ((ratio < 0.7) | (ratio > 1.3))).sum()) > 0
    assert leaking == int((container.inside_walls(state.position, 0.01, dim) & fluid).sum()) > 0
