"""Shepard filter and density diffusion act as their papers say."""
import numpy as np
import pytest

from fsi.build.boxes import lattice
from fsi.build.case import CaseBuilder
from fsi.sph.kernels import kernel_values
from fsi.sph.particles import SINGLE_ROUNDOFF
from fsi.config import SPHParameters
from fsi.sph.neighbors import CellList
from fsi.sph.rates import FluidRates
from fsi.sph.terms.shepard import apply_shepard


def still_tank(**changes):
    options = dict(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    options.update(changes)
    p = SPHParameters(**options)
    return CaseBuilder(p).add_fluid_block((0, 0, 0), (0.6, 0, 0.4)).add_tank((0, 0, 0), (0.6, 0, 0.5)).build("tank")


def test_shepard_filter_smooths_noise_and_keeps_smooth_fields():
    case = still_tank()
    state = case.state
    smooth = state.density.copy()
    rng = np.random.default_rng(6)
    noise = 2.0 * rng.normal(size=state.count) * state.fluid
    state.density[:] = smooth + noise
    cells = CellList.build(state.position, case.parameters.support_radius_m)
    apply_shepard(state, cells, FluidRates(case.parameters).constants)
    fluid = state.fluid
    interior = fluid & (state.position[:, 2] < 0.3)
    residual = state.density - smooth
    # a kernel-weighted mean of independent noise keeps sqrt(sum W^2) / sum W of it
    h = case.parameters.smoothing_length_m
    offsets = np.linalg.norm(lattice((-0.2, 0, -0.2), (0.2, 0, 0.2), 0.02, 2) - [0.01, 0, 0.01], axis=1)
    w = kernel_values(offsets, h, case.parameters.kernel, 2)
    expected_ratio = np.sqrt(np.sum(w ** 2)) / np.sum(w)
    ratio = np.std(residual[interior]) / np.std(noise[interior])
    assert ratio == pytest.approx(expected_ratio, rel=0.15)
    assert ratio < 0.5
    # boundary densities are not touched
    np.testing.assert_array_equal(state.density[~fluid], smooth[~fluid])
    # a smooth (hydrostatic) field survives: less than 0.2 % change inside
    state.density[:] = smooth
    apply_shepard(state, cells, FluidRates(case.parameters).constants)
    assert np.max(np.abs(state.density[interior] / smooth[interior] - 1)) < 2e-3


def test_shepard_filter_scales_the_verlet_history_by_the_same_factor():
    """rho^{n-1} gets the correction rho^n got, so that the two interleaved
    leapfrog sequences of the Verlet scheme are not pulled apart."""
    case = still_tank()
    state = case.state
    state.density[:] *= 1 + 0.01 * np.random.default_rng(7).normal(size=state.count) * state.fluid
    before = state.density.copy()
    state.density_previous[:] = before * 1.002
    cells = CellList.build(state.position, case.parameters.support_radius_m)
    apply_shepard(state, cells, FluidRates(case.parameters).constants)
    assert np.abs(state.density / before - 1).max() > 1e-3          # the filter did change densities
    # three roundings to single precision: the history, the filtered density, the history scaled
    np.testing.assert_allclose(state.density_previous / state.density, 1.002, rtol=4 * SINGLE_ROUNDOFF)


def test_the_shepard_filter_goes_through_its_kept_work_array():
    """No allocation in the step: a second call filters through the array the
    first returned, with the result of a fresh one."""
    case = still_tank()
    case.state.density[:] *= 1 + 0.01 * np.random.default_rng(3).normal(size=case.state.count) * case.state.fluid
    cells = CellList.build(case.state.position, case.parameters.support_radius_m)
    constants = FluidRates(case.parameters).constants
    again = case.state.copy()
    work = apply_shepard(case.state, cells, constants)
    assert apply_shepard(again, cells, constants, work) is work
    np.testing.assert_array_equal(again.density, case.state.density)
    shorter = work[:10].copy()
    assert len(apply_shepard(again, cells, constants, shorter)) == again.count     # too short: replaced


def diffusion_rate_at_rest(kind):
    case = still_tank(density_diffusion=kind)
    cells = CellList.build(case.state.position, case.parameters.support_radius_m)
    rates = FluidRates(case.parameters)(case.state, cells)
    return case.state, rates.density_rate


def test_diffusion_of_a_hydrostatic_column():
    """At rest continuity gives no rate; what is left is diffusion. Molteni &
    Colagrossi diffuse the hydrostatic density profile where it is cut off
    (free surface, floor); Fourtakas et al. (2019) subtract the hydrostatic
    part and leave still water nearly still."""
    state, molteni = diffusion_rate_at_rest("molteni")
    _, fourtakas = diffusion_rate_at_rest("fourtakas")
    _, none = diffusion_rate_at_rest("none")
    fluid = state.fluid
    np.testing.assert_allclose(none[fluid], 0.0, atol=1e-9)
    surface = fluid & (state.position[:, 2] > 0.37)
    # rho0 g / c0^2 x c0 x dp-scale: Molteni's surface rate is of this order
    assert np.abs(molteni[surface]).min() > 10.0
    assert np.abs(fourtakas[fluid]).max() < 0.1 * np.abs(molteni[fluid]).max()
    assert np.abs(fourtakas[surface]).max() < 0.01 * np.abs(molteni[surface]).max()


@pytest.mark.parametrize("x", [0.0, 3e-3, -3e-3, 0.0099, -0.0099, 0.0101, 0.2, -0.2])
def test_fourtakas_hydrostatic_part_matches_the_inverse_tait_law(x):
    """The pair's two hydrostatic differences, from a series below
    SERIES_LIMIT and from powers above it, are rho0 [(1 +- x)^(1/gamma) - 1]
    to 1e-10 kg/m^3, with the pair's own density difference on top."""
    from fsi.sph.terms.diffusion import FOURTAKAS, MOLTENI_COLAGROSSI, density_differences
    rho0, gamma, b = 1000.0, 7.0, 1.68e5
    gravity_dot_r = x * b / rho0
    psi_ab, psi_ba = density_differences(FOURTAKAS, 1001.5, 1000.25, gravity_dot_r, rho0, b, gamma)
    exact_ab = 1.25 - rho0 * ((1.0 + x) ** (1.0 / gamma) - 1.0)
    exact_ba = -1.25 - rho0 * ((1.0 - x) ** (1.0 / gamma) - 1.0)
    assert abs(psi_ab - exact_ab) < 1e-10
    assert abs(psi_ba - exact_ba) < 1e-10
    assert density_differences(MOLTENI_COLAGROSSI, 1001.5, 1000.25, gravity_dot_r, rho0, b, gamma) == (1.25, -1.25)
