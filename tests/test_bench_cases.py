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
    return {"case": case, "size": size, "threads": threads, "particles": 10, "fluid_particles": 4,
            "particle_steps_per_s": rate, "fluid_particle_steps_per_s": 0.4 * rate, "wall_s_per_simulated_s": 1.0,
            "peak_rss_bytes": 10.0, "bytes_per_particle": 1.0, "bytes_per_particle_above_baseline": 0.5,
            "private_bytes_per_particle": 0.8, "fraction_of_floor": 0.5}


def test_summary_takes_the_two_thread_runs_at_each_cases_summary_size():
    """medium for the two dam breaks, DualSPHysics's dp (large) for dambreak_obstacle3d."""
    names = ("dambreak2d", "dambreak3d", "dambreak_obstacle3d")
    rows = [_row(c, s, t, float(t) + (10.0 if s == BENCH_CASES[c].summary_size else 0.0))
            for c in names for s in ("small", "medium", "large") for t in (1, 2)]
    chosen = summary(rows)
    assert set(chosen) == set(names)
    assert all(entry["particle_steps_per_s"] == 12.0 and entry["threads"] == 2 for entry in chosen.values())
    assert chosen["dambreak_obstacle3d"]["size"] == "large" and chosen["dambreak3d"]["size"] == SUMMARY_SIZE
    for entry in chosen.values():
        assert {"particles", "particle_steps_per_s", "fluid_particle_steps_per_s", "wall_s_per_simulated_s",
                "bytes_per_particle"} <= set(entry)
        assert entry["fluid_particle_steps_per_s"] == pytest.approx(0.4 * 12.0)


def test_cost_flatness_is_the_spread_of_throughput_over_sizes():
    rows = [dict(_row("dambreak3d", s, 2, rate), pair_steps_per_s=pair_rate)
            for s, rate, pair_rate in (("small", 4.0, 40.0), ("medium", 5.0, 90.0), ("large", 3.2, 80.0))]
    assert cost_flatness(rows, "dambreak3d", 2) == pytest.approx(5.0 / 3.2)
    assert cost_flatness(rows, "dambreak3d", 2, per="pair") == pytest.approx(90.0 / 40.0)
    rows[0]["fluid_particle_steps_per_s"] = 1.0
    assert cost_flatness(rows, "dambreak3d", 2, per="fluid") == pytest.approx(2.0 / 1.0)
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


def test_a_window_measurement_steps_through_the_cases_simulated_time(monkeypatch):
    """A case with a window (dambreak_obstacle3d: the first 0.03 s) runs to
    it and reports the steps taken, the simulated time and the fluid rate."""
    from dataclasses import replace
    from fsi.workflows import bench as bench_module
    short = replace(BENCH_CASES["dambreak_obstacle3d"], window_s=0.002)
    monkeypatch.setitem(bench_module.BENCH_CASES, "dambreak_obstacle3d", short)
    assert bench_module.default_steps("dambreak_obstacle3d", "small") == 0
    import numba
    threads = numba.get_num_threads()
    result = bench_module.measure("dambreak_obstacle3d", "small", 1, 0)
    assert numba.get_num_threads() == threads      # the process's own count back (later tests compare runs bit for bit)
    assert result["simulated_s"] + 2 * 1.5e-4 > 0.002 > result["simulated_s"] - 1e-3
    assert result["steps"] > 5
    assert result["fluid_particle_steps_per_s"] == pytest.approx(
        result["fluid_particles"] * result["steps"] / result["wall_s"])
    assert result["wall_s_per_simulated_s"] == pytest.approx(result["wall_s"] / result["simulated_s"])
    with pytest.raises(ValueError, match="no window"):
        bench_module.measure("dambreak2d", "small", 1, 0)


def test_a_failed_measuring_process_is_reported_with_its_own_error():
    from fsi.workflows.bench import _measure_in_subprocess
    with pytest.raises(RuntimeError, match=r"(?s)dambreak2d huge on 1 thread.*KeyError: 'huge'"):
        _measure_in_subprocess("dambreak2d", "huge", 1, 1)


def test_repeats_keep_each_rows_fastest_run_its_slowest_beside_it_and_the_largest_memory():
    runs = [dict(_row("dambreak2d", "small", 2, rate), bytes_per_particle=memory)
            for rate, memory in ((3.0, 150.0), (4.0, 140.0), (3.5, 160.0))]
    runs.append(_row("dambreak2d", "medium", 2, 9.0))
    runs[0]["fluid_particle_steps_per_s"] = 0.5
    rows = {r["size"]: r for r in best_of_repeats(runs)}
    assert rows["small"]["particle_steps_per_s"] == 4.0
    assert rows["small"]["slowest_particle_steps_per_s"] == 3.0
    assert rows["small"]["slowest_fluid_particle_steps_per_s"] == 0.5
    assert rows["small"]["bytes_per_particle"] == 160.0
    assert rows["small"]["repeats"] == 3 and rows["medium"]["repeats"] == 1


def test_the_obstacle_case_is_dualsphysics_casedambreak():
    """At its dp the fluid sits on DualSPHysics's lattice: 47 x 78 x 35 =
    128,310 particles one dp off the walls' inner layer, the scheme as the
    XML sets it (no XSPH, no Shepard filter, Fourtakas diffusion 0.1,
    c0 = 20 sqrt(g 0.3)); the building stands in the tank."""
    bench = BENCH_CASES["dambreak_obstacle3d"]
    assert bench.spacing_m[bench.summary_size] == 0.0085
    case = build_bench_case(bench, bench.summary_size)
    p = case.parameters
    assert case.fluid_count == 47 * 78 * 35
    fluid = case.state.position[case.state.fluid]
    dp = p.particle_spacing_m
    np.testing.assert_allclose(fluid.min(axis=0), [dp, dp, dp], atol=1e-9)
    np.testing.assert_allclose(fluid.max(axis=0), [47 * dp, 78 * dp, 35 * dp], atol=1e-9)
    wall = case.state.position[~case.state.fluid]
    far = (wall[:, 0] > 1.5) & (wall[:, 2] > 0.1) & (np.abs(wall[:, 1] - 0.33) < 0.2)
    assert wall[far, 0].min() == pytest.approx(188 * dp)        # the far wall's inner layer: 1.598 m
    assert wall[:, 2].min() == pytest.approx(-3 * dp)
    building = wall[(wall[:, 0] > 0.85) & (wall[:, 0] < 1.1) & (wall[:, 2] > 0.0) & (np.abs(wall[:, 1] - 0.3) < 0.1)]
    assert building[:, 0].min() == pytest.approx(106 * dp) and building[:, 2].max() == pytest.approx(52 * dp)
    assert p.xsph_epsilon == 0.0 and p.shepard_every_steps == 0
    assert p.density_diffusion.value == "fourtakas" and p.density_diffusion_delta == 0.1
    assert p.sound_speed_m_s == pytest.approx(20.0 * np.sqrt(9.81 * 0.3))
    assert p.smoothing_length_m == pytest.approx(np.sqrt(3.0) * dp)
    coarse = [build_bench_case(bench, size).fluid_count for size in ("small", "medium")]
    assert coarse[0] < coarse[1] < case.fluid_count


def test_mdbc_cost_is_its_time_per_step_over_dbcs_on_the_same_case():
    from fsi.workflows.bench import wall_cost_ratios
    rows = [dict(_row("dambreak3d", "medium", 2, 8.0), wall_treatment="dbc"),
            dict(_row("dambreak3d", "medium", 2, 5.0), wall_treatment="mdbc"),
            dict(_row("dambreak2d", "medium", 2, 9.0), wall_treatment="mdbc")]    # no DBC row beside it
    assert wall_cost_ratios(rows) == [{"case": "dambreak3d", "size": "medium", "threads": 2,
                                       "mdbc_over_dbc": pytest.approx(1.6)}]
    chosen = summary(rows)
    assert chosen["dambreak3d"]["mdbc_over_dbc"] == pytest.approx(1.6)
    assert chosen["dambreak3d"]["particle_steps_per_s"] == 8.0           # the DBC row's figures
    assert "dambreak2d" not in chosen


def test_the_bench_case_is_built_with_the_wall_treatment_asked_for():
    case = build_bench_case(BENCH_CASES["dambreak_obstacle3d"], "small", "mdbc")
    assert case.parameters.wall_treatment.value == "mdbc" and len(case.state.ghost_offset) == case.state.count
    with pytest.raises(ValueError, match="unknown wall treatment 'gdbc'"):
        build_bench_case(BENCH_CASES["dambreak3d"], "small", "gdbc")
