"""The fused pair loop (fsi.sph.rates) takes each pair once and gives both
particles their share. It must give what each particle's own sum over its
neighbours gives, the equations as written (seed Eqs. 5-7 and 9, Monaghan's
tensile term, Lo & Shao's laminar viscosity, Fourtakas's diffusion, DBC
contact of a body with the walls), whether the particles are one work chunk
or several, whose crossing pairs are taken in a second pass, and whether
the pairs come from a scan of the cells or from a pair list with a skin
(fsi.sph.pair_list), which must never miss a pair."""
import math

import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import DensityDiffusion, SPHParameters
from fsi.build.geometry import box_mesh, box_prism
from fsi.sph.kernels import kernel_and_gradient
from fsi.sph.neighbors import CellList
from fsi.sph.pair_list import PairList
from fsi.sph.particles import SINGLE_ROUNDOFF, ParticleKind
from fsi.sph.rates import PAIR_LIST_SKIN, FluidRates
from fsi.sph.terms import diffusion
from fsi.sph.terms.eos import pressure as eos_pressure, sound_speed
from fsi.sph.terms.laminar import laminar_factor
from fsi.sph.terms.momentum import pressure_coefficient
from fsi.sph.terms.tensile import artificial_pressure, tensile_term
from fsi.sph.terms.viscosity import monaghan_pi, mu
from fsi.sph.terms.xsph import xsph_weight
from oracles import brute_force_neighbour_lists

FLUID, BODY, FIXED = int(ParticleKind.FLUID), int(ParticleKind.BODY_BOUNDARY), int(ParticleKind.FIXED_BOUNDARY)


def scene(dim):
    """Fluid with a body in it, resting on the tank's floor so that it touches
    the wall, every particle moving and the densities disturbed."""
    dp = 0.02 if dim == 2 else 0.04
    # h = 1.6 dp: no two lattice points exactly 2h apart (sqrt(dim) dp puts some there, where
    # the last bit of the distance decides whether the pair is in)
    p = SPHParameters(dim=dim, particle_spacing_m=dp, sound_speed_m_s=15.0, laminar_viscosity_m2_s=1e-3,
                      density_diffusion=DensityDiffusion.FOURTAKAS, smoothing_ratio=1.6)
    depth = 0.0 if dim == 2 else 0.2
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.32, depth, 0.24)).add_tank((0, 0, 0), (0.32, depth, 0.32))
    centre = (0.16, 0.5 * depth, 0.5 * dp + 0.04)
    builder.add_body("box", box_prism(0.1, 0.08, centre) if dim == 2 else box_mesh((0.1, 0.1, 0.08), centre),
                     density_kg_m3=800.0)
    state = builder.build("mixed").state
    rng = np.random.default_rng(dim)
    state.velocity[:] = rng.normal(0.0, 0.1, state.velocity.shape) * (state.kind != FIXED)[:, None]
    if dim == 2:
        state.velocity[:, 1] = 0.0
    state.density[:] *= 1.0 + rng.uniform(-0.01, 0.01, state.count)      # pressures of both signs
    return p, state


def own_neighbour_sums(p, state, pressure, constants):
    """Every particle's sums over all its neighbours, pair by pair in Python."""
    c = constants
    n = state.count
    kind, x, v, rho, m = state.kind, state.position, state.velocity.astype(float), state.density.astype(float), \
        state.mass.astype(float)
    acceleration, density_rate, xsph, contact = np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3))
    max_mu = np.zeros(n)
    for a, neighbours in enumerate(brute_force_neighbour_lists(x, c.support)):
        c_a = sound_speed(rho[a], c.rho0, c.c0, c.gamma)
        for b in neighbours:
            fluid_pair = kind[a] == FLUID and kind[b] == FLUID
            is_contact = kind[a] == BODY and kind[b] != FLUID and (kind[b] != BODY or state.group[b] != state.group[a])
            if not (kind[a] == FLUID or kind[b] == FLUID or is_contact):
                continue
            r = x[a] - x[b]
            r2 = float(r @ r)
            w, factor = kernel_and_gradient(math.sqrt(r2), 1.0 / c.h, c.alpha_d, c.kernel_id)
            g = factor * r
            v_ab = v[a] - (0.0 if is_contact and kind[b] == FIXED else v[b])
            density_rate[a] += m[b] * float(v_ab @ g)                                          # Eq. 7
            mu_ab = mu(float(v_ab @ r), r2, c.h, c.eta2)
            max_mu[a] = max(max_mu[a], abs(mu_ab))
            coefficient = pressure_coefficient(pressure[a], rho[a], pressure[b], rho[b])         # Eq. 5
            alpha = c.alpha_visc if fluid_pair else (c.alpha_visc_contact if is_contact else c.alpha_visc_wall)
            if mu_ab < 0.0:                                                                     # Eq. 6
                coefficient += monaghan_pi(mu_ab, c_a, sound_speed(rho[b], c.rho0, c.c0, c.gamma), rho[a], rho[b],
                                           alpha)
            coefficient += tensile_term(artificial_pressure(pressure[a], rho[a]),
                                        artificial_pressure(pressure[b], rho[b]), w * c.tensile_inverse_w_dp)
            if is_contact:
                contact[a] -= m[b] * coefficient * g
                continue
            acceleration[a] += -m[b] * coefficient * g + m[b] * laminar_factor(
                c.laminar_nu, float(r @ g), rho[a], rho[b], r2, c.eta2) * v_ab
            if fluid_pair:
                xsph[a] -= c.xsph_eps * xsph_weight(m[b], rho[a], rho[b], w) * v_ab                # Eq. 9
                psi = rho[a] - rho[b]            # Fourtakas et al. (2019): less the hydrostatic difference
                if c.diffusion_id == diffusion.FOURTAKAS:
                    psi -= c.rho0 * ((1.0 + c.rho0 * float(np.dot(c.gravity, r)) / c.tait_b) ** (1.0 / c.gamma) - 1.0)
                density_rate[a] += diffusion.diffusion_contribution(c.delta_h_c0, psi, float(r @ g), r2, c.eta2,
                                                                    m[b], rho[b])
        if kind[a] == FLUID:
            acceleration[a] += c.gravity
    return acceleration, density_rate, xsph, contact, max_mu


@pytest.mark.parametrize("pair_list", [False, True], ids=["cell scan", "pair list"])
@pytest.mark.parametrize("dim", [2, 3])
def test_each_pair_once_gives_each_particle_its_own_neighbour_sums_on_one_chunk_or_several(dim, pair_list):
    p, state = scene(dim)
    cells = CellList.build(state.position, p.support_radius_m, state.kind, reach=2)
    results = [FluidRates(p, work_chunks=chunks, pair_list=pair_list)(state, cells) for chunks in (1, 3, 40)]
    # the loop's pressures: Eq. 8 in double from the single-precision densities
    pressure = eos_pressure(state.density, 1000.0, p.tait_b_pa, 7.0)
    assert np.all(pressure[state.kind == FLUID] < 0) is np.False_       # both signs present
    expected = own_neighbour_sums(p, state, pressure, FluidRates(p).constants)
    neighbours = max(len(found) for found in brute_force_neighbour_lists(state.position, p.support_radius_m))
    for rates in results:
        got = (rates.acceleration, rates.density_rate, rates.xsph_velocity, rates.contact_acceleration)
        for value, reference in zip(got, expected):
            # the later particle's half is added into single precision, one rounding per neighbour
            tolerance = (neighbours + 1) * SINGLE_ROUNDOFF * np.abs(reference).max()
            np.testing.assert_allclose(value, reference, rtol=0, atol=tolerance)
        wet = expected[4] > 0
        sound = np.array([sound_speed(float(d), 1000.0, p.sound_speed_m_s, 7.0) for d in state.density[wet]])
        np.testing.assert_allclose(rates.signal_speed[wet], sound + expected[4][wet], rtol=1e-6)
    assert np.abs(expected[3]).max() > 0                  # the body touches the floor: contact was compared


def test_the_threads_runs_hold_equal_work_a_wet_wall_particle_half_a_fluid_one_a_dry_one_none():
    from fsi.sph.work_split import work_balanced_bounds
    fluid, wall = int(ParticleKind.FLUID), int(ParticleKind.FIXED_BOUNDARY)
    kind = np.array([fluid, wall, wall, wall, wall, fluid, fluid, wall], dtype=np.int8)
    cell_of = np.arange(8, dtype=np.int32)                  # a cell each
    wet = np.array([True] * 7 + [False])                   # the last wall particle is dry
    bounds = np.empty(3, dtype=np.int64)
    work_balanced_bounds(np.arange(8, dtype=np.int32), kind, cell_of, wet, bounds)
    # work 2 1 1 1 | 1 2 2 0: five each (equal fluid counts would have split after the sixth)
    assert bounds.tolist() == [0, 4, 8]


def test_pairs_crossing_between_long_runs_go_in_one_parallel_pass_that_writes_disjoint_rows():
    from fsi.workflows.bench import BENCH_CASES, build_bench_case
    case = build_bench_case(BENCH_CASES["dambreak2d"], "small")
    p, state = case.parameters, case.state
    state.velocity[:] = np.random.default_rng(3).normal(0.0, 0.1, state.velocity.shape) * state.fluid[:, None]
    cells = CellList.build(state.position, p.support_radius_m, state.kind)
    four = FluidRates(p, work_chunks=4)
    passes = four._passes(cells, state.kind)
    assert [len(tasks) for tasks in passes] == [4, 3]       # the runs, then their three crossings at once
    for tasks in passes:
        written = sorted((first, max(end, partner_end)) for first, end, _, partner_end in tasks)
        assert all(earlier[1] <= later[0] for earlier, later in zip(written, written[1:]))
    split = four(state, cells)
    whole = FluidRates(p, work_chunks=1)(state, cells)
    neighbours = max(len(found) for found in brute_force_neighbour_lists(state.position, p.support_radius_m))
    for field in ("acceleration", "density_rate", "xsph_velocity"):
        reference = getattr(whole, field)
        np.testing.assert_allclose(getattr(split, field), reference, rtol=0,
                                   atol=2 * (neighbours + 1) * SINGLE_ROUNDOFF * np.abs(reference).max())
    np.testing.assert_array_equal(split.signal_speed, whole.signal_speed)


def rates_of(rates):
    return [getattr(rates, field).copy() for field in ("acceleration", "density_rate", "xsph_velocity", "signal_speed")]


def assert_same_rates(got, expected, neighbours):
    for value, reference in zip(got, expected):
        np.testing.assert_allclose(value, reference, rtol=0,
                                   atol=2 * (neighbours + 1) * SINGLE_ROUNDOFF * np.abs(reference).max())


def test_the_pair_list_holds_every_interacting_pair_within_support_and_skin_once():
    p, state = scene(2)
    pairs = PairList(p.support_radius_m, 0.1 * p.support_radius_m)
    pairs.update(state, CellList.build(state.position, p.support_radius_m, state.kind))
    listed = set()
    for row in range(state.count):
        partners = pairs.partners[pairs.row_start[row]:pairs.row_start[row] + pairs.counts[row]]
        assert np.all(np.diff(partners) > 0) and np.all(partners > row)       # rising, later in the order
        a = pairs.order[row]
        listed.update((min(a, b), max(a, b)) for b in pairs.order[partners])
    fluid = state.kind == FLUID
    expected = {(a, b) for a, found in enumerate(brute_force_neighbour_lists(state.position, 1.1 * p.support_radius_m))
                for b in found if a < b and (fluid[a] or fluid[b])}
    assert listed == expected
    assert np.all(np.diff(pairs.row_start) == pairs.counts)       # rows end to end, no room between them
    assert len(pairs.partners) >= pairs.row_start[-1]


def test_a_pair_list_is_kept_while_no_particle_moved_half_its_skin_and_still_finds_the_pairs_that_closed_in():
    """Two fluid particles alone, support + 0.8 skin apart: each moves 0.45
    skin towards the other, so the list is kept, and they now interact."""
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=15.0)
    support, skin = p.support_radius_m, PAIR_LIST_SKIN * p.support_radius_m
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.1, 0.0, 0.02))
    state = builder.build("two").state
    state.keep(np.arange(state.count) < 2)
    state.position[:] = [[0.0, 0.0, 0.0], [support + 0.8 * skin, 0.0, 0.0]]
    listed, scanned = FluidRates(p, pair_list=True), FluidRates(p, pair_list=False)

    def rates(rates_function):
        return rates_function(state, CellList.build(state.position, support, state.kind))
    assert np.all(rates(listed).density_rate == 0) and listed.pair_list.builds == 1
    state.position[:, 0] += [0.45 * skin, -0.45 * skin]
    state.velocity[:, 0] = [0.1, -0.1]
    got = rates(listed)
    assert listed.pair_list.builds == 1                        # kept
    assert np.all(got.density_rate > 0)                        # the pair, approaching
    assert_same_rates(rates_of(got), rates_of(rates(scanned)), 1)
    state.position[0, 0] += 0.2 * skin                          # 0.65 skin from where the list was built
    rates(listed)
    assert listed.pair_list.builds == 2


def test_a_pair_list_is_found_anew_when_the_rows_are_renumbered():
    p, state = scene(2)
    cells = CellList.build(state.position, p.support_radius_m, state.kind)
    listed = FluidRates(p, pair_list=True)
    listed(state, cells)
    state.permute(np.arange(state.count)[::-1].copy())
    cells = CellList.build(state.position, p.support_radius_m, state.kind)
    got = rates_of(listed(state, cells))
    assert listed.pair_list.builds == 2
    neighbours = max(len(found) for found in brute_force_neighbour_lists(state.position, p.support_radius_m))
    assert_same_rates(got, rates_of(FluidRates(p, pair_list=False)(state, cells)), neighbours)
