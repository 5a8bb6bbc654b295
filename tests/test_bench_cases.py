"""The benchmark measures the sizes and schemes the throughput figures quote
(2D: about 2e4 particles, Wendland, h = 1.41 dp; 3D: about 1.7e5, cubic,
h = 1.73 dp, and 1e4 and 1e6 around it), and its floor computes the same
pressure and continuity terms as the solver."""
import numpy as np
import pytest

from fsi.workflows.bench import (BENCH_CASES, SUMMARY_SIZE, best_of_repeats, build_bench_case, cost_flatness,
                                 summary)
from fsi.workflows.bench.floor import floor_pass, fluid_pairs
from fsi.config import KernelName
from fsi.sph.neighbors import neighbour_lists
from fsi.sph.particles import SINGLE_ROUNDOFF
from fsi.system import Simulation
from fsi.sph.terms.eos import pressure as eos_pressure
from oracles import brute_force_neighbour_lists


def test_bench_cases_have_the_quoted_sizes_and_schemes():
    two = build_bench_case(BENCH_CASES["dambreak2d"])
    three = build_bench_case(BENCH_CASES["dambreak3d"])
    assert 1.5e4 <= two.state.count <= 3e4
    assert 1.4e5 <= three.state.count <= 2.0e5
    assert two.parameters.kernel is KernelName.WENDLAND_C2
    assert two.parameters.smoothing_length_m == pytest.approx(1.41 * two.parameters.particle_spacing_m)
    assert three.parameters.kernel is KernelName.CUBIC_SPLINE
    assert three.parameters.smoothing_length_m == pytest.approx(1.73 * three.parameters.particle_spacing_m)


@pytest.mark.parametrize("name", ["dambreak2d", "dambreak3d"])
def test_the_sizes_span_1e4_to_1e6_particles(name):
    """The range the cost per particle-step is to stay flat over (issue 7)."""
    small = build_bench_case(BENCH_CASES[name], "small").state.count
    large = build_bench_case(BENCH_CASES[name], "large").state.count
    assert 1e4 <= small <= 2e4
    assert 0.8e6 <= large <= 1.3e6


def test_the_floor_computes_the_solvers_pressure_and_continuity_terms():
    """At rest (no viscosity, no XSPH) and without the tensile correction the
    solver's fluid acceleration is the floor's plus gravity, and its density
    rate the floor's."""
    case = build_bench_case(BENCH_CASES["dambreak2d"], "small")
    case.parameters = case.parameters.with_changes(tensile_correction=False)
    simulation = Simulation(case)
    state = simulation.state
    state.velocity[:] = np.random.default_rng(0).normal(0.0, 0.01, state.velocity.shape) * state.fluid[:, None]
    rates = simulation.evaluate(state, 0.0)
    cells, c = simulation.cells, simulation.fluid_rates.constants

    def tait(density):                    # the solver's pressures: Eq. 8 in double from the densities
        return eos_pressure(density, c.rho0, c.tait_b, c.gamma)
    acceleration = np.zeros((state.count, 3))
    density_rate = np.zeros(state.count)
    floor_pass(state.position, state.velocity, state.density, tait(state.density), state.mass, cells.cell_start,
               cells.order, cells.cell_of, cells.shape, cells.reach, c.h, c.alpha_d, c.kernel_id, acceleration, density_rate)
    fluid = state.fluid
    # the solver stores density rates in single precision (fsi.sph.rates.Rates)
    scale = np.abs(density_rate[fluid]).max()
    np.testing.assert_allclose(rates.density_rate[fluid], density_rate[fluid], rtol=1e-5, atol=1e-6 * scale)
    # the solver adds viscosity for approaching pairs; compare where it cannot act: the pressure part alone
    state.velocity[:] = 0.0
    rates = simulation.evaluate(state, 0.0)
    floor_pass(state.position, state.velocity, state.density, tait(state.density), state.mass, cells.cell_start,
               cells.order, cells.cell_of, cells.shape, cells.reach, c.h, c.alpha_d, c.kernel_id, acceleration, density_rate)
    # The solver takes each pair once and adds the later particle's half into its single-precision
    # row (fsi.sph.rates): a rounding per neighbour at most, at the scale of the largest acceleration
    neighbours = max(len(found) for found in neighbour_lists(state.position, c.support))
    np.testing.assert_allclose(acceleration[fluid] + case.parameters.gravity_m_s2, rates.acceleration[fluid],
                               rtol=1e-9, atol=(neighbours + 1) * SINGLE_ROUNDOFF * np.abs(acceleration).max())


def _row(case, size, threads, rate):
    return {"case": case, "size": size, "threads": threads, "particles": 10, "particle_steps_per_s": rate,
            "peak_rss_bytes": 10.0, "bytes_per_particle": 1.0, "bytes_per_particle_above_baseline": 0.5,
            "private_bytes_per_particle": 0.8, "fraction_of_floor": 0.5}


def test_summary_takes_the_two_thread_runs_at_the_summary_size():
    rows = [_row(c, s, t, float(t) + (10.0 if s == SUMMARY_SIZE else 0.0))
            for c in ("dambreak2d", "dambreak3d") for s in ("small", SUMMARY_SIZE) for t in (1, 2)]
    chosen = summary(rows)
    assert set(chosen) == {"dambreak2d", "dambreak3d"}
    assert all(entry["particle_steps_per_s"] == 12.0 and entry["threads"] == 2 for entry in chosen.values())
    for entry in chosen.values():
        assert {"particles", "particle_steps_per_s", "bytes_per_particle"} <= set(entry)


def test_cost_flatness_is_the_spread_of_throughput_over_sizes():
    rows = [dict(_row("dambreak3d", s, 2, rate), pair_steps_per_s=pair_rate)
            for s, rate, pair_rate in (("small", 4.0, 40.0), ("medium", 5.0, 90.0), ("large", 3.2, 80.0))]
    assert cost_flatness(rows, "dambreak3d", 2) == pytest.approx(5.0 / 3.2)
    assert cost_flatness(rows, "dambreak3d", 2, per="pair") == pytest.approx(90.0 / 40.0)
    assert cost_flatness(rows, "dambreak3d", 1) is None


def test_the_benchs_pair_count_is_the_pairs_within_the_support_with_fluid_in_them_each_once():
    """The work per particle the bench reports beside its throughput: the dry
    walls of a coarse tank have no pairs, so a small case has fewer per particle."""
    simulation = Simulation(build_bench_case(BENCH_CASES["dambreak2d"], "small"))
    state = simulation.state
    fluid = state.fluid
    expected = sum(int(np.count_nonzero(fluid[found[found > a]] | fluid[a]))
                   for a, found in enumerate(brute_force_neighbour_lists(state.position,
                                                                         simulation.parameters.support_radius_m)))
    assert fluid_pairs(simulation) == expected
    assert expected < 0.5 * sum(len(found) for found in neighbour_lists(state.position,
                                                                        simulation.parameters.support_radius_m))


def test_a_failed_measuring_process_is_reported_with_its_own_error():
    from fsi.workflows.bench import _measure_in_subprocess
    with pytest.raises(RuntimeError, match=r"(?s)dambreak2d huge on 1 thread.*KeyError: 'huge'"):
        _measure_in_subprocess("dambreak2d", "huge", 1, 1)


def test_repeats_keep_each_rows_fastest_run_its_slowest_beside_it_and_the_largest_memory():
    runs = [dict(_row("dambreak2d", "small", 2, rate), bytes_per_particle=memory)
            for rate, memory in ((3.0, 150.0), (4.0, 140.0), (3.5, 160.0))]
    runs.append(_row("dambreak2d", "medium", 2, 9.0))
    rows = {r["size"]: r for r in best_of_repeats(runs)}
    assert rows["small"]["particle_steps_per_s"] == 4.0
    assert rows["small"]["slowest_particle_steps_per_s"] == 3.0
    assert rows["small"]["bytes_per_particle"] == 160.0
    assert rows["small"]["repeats"] == 3 and rows["medium"]["repeats"] == 1
