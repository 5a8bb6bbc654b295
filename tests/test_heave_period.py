"""Heave periods: the linear potential-flow tank modes (fsi.validation.potential_flow)
that the floating-body cases take their reference period from, and the
crests and troughs that a run's period is measured by."""
import math

import numpy as np
import pytest

from fsi.config import ConfigError
from fsi.validation.potential_flow import FloatingBox, Tank, sloshing_periods_s, tank_modes
from fsi.validation.common import swing_period, swing_turns

RHO, G = 1000.0, 9.81


@pytest.mark.parametrize("width_m, spacing_m", [(None, 0.002), (0.14, 0.005)])
def test_an_empty_tanks_modes_are_the_analytic_sloshing_periods(width_m, spacing_m):
    # omega^2 = g k tanh(k H): the free surface and the walls, with no box
    tank = Tank(length_m=0.15, water_depth_m=0.052, width_m=width_m)
    modes = tank_modes(tank, grid_spacing_m=spacing_m)
    expected = sloshing_periods_s(tank, count=4)
    assert np.allclose(modes.periods_s[:4], expected, rtol=0.005)


def test_a_box_filling_a_narrow_tank_heaves_as_a_u_tube():
    # A 2 m box in a tank 2 cm wider on each side, 2 cm off the floor: the
    # water under it flows out as a thin layer (u = U x / h) and up the gaps
    # as columns (w = U B / 2 gap), which gives the added mass; the gaps'
    # small free surface the stiffness. The corners where the flow turns add
    # a share of order gap / B (1 %).
    box, gap, clearance, draft = 2.0, 0.02, 0.02, 0.1
    tank = Tank(length_m=box + 2 * gap, water_depth_m=clearance + draft)
    floating = FloatingBox(length_m=box, height_m=2 * draft, relative_density=0.5)
    mass = RHO * draft * box
    added_mass = RHO * (box ** 3 / (12 * clearance) + box ** 2 * (clearance + draft) / (2 * gap))
    stiffness = RHO * G * box * (1 + box / (2 * gap))
    expected = 2 * math.pi * math.sqrt((mass + added_mass) / stiffness)
    modes = tank_modes(tank, grid_spacing_m=gap / 4, box=floating)
    assert modes.heave_period_s() == pytest.approx(expected, rel=0.015)
    assert abs(modes.heave_response).max() == pytest.approx(1.0, abs=1e-6)


def test_the_rising_blocks_heave_period_converges_with_the_grid():
    # the 2D section of the Qiu et al. (2017) block in its 150 mm tank
    tank = Tank(length_m=0.15, water_depth_m=0.052)
    block = FloatingBox(length_m=0.049, height_m=0.024, relative_density=0.80052)
    coarse, fine = (tank_modes(tank, grid_spacing_m=h, box=block) for h in (0.004, 0.002))
    assert fine.heave_period_s() == pytest.approx(coarse.heave_period_s(), rel=0.01)
    # its heave is one mode: the tank's sloshing hardly takes part
    assert abs(fine.heave_response).max() > 0.95
    assert fine.heave_response.sum() == pytest.approx(1.0, abs=1e-9)
    # the water that the box moves adds 1.0 x its mass: the period is 1.4 x
    # that of the hydrostatic spring alone
    bare = 2 * math.pi * math.sqrt(0.80052 * 0.024 / G)
    assert fine.heave_period_s() > 1.3 * bare


def test_twin_sloshing_modes_either_side_of_the_box_leave_the_heave_shares_whole():
    """A box centred in its tank has water on either side of it whose
    sloshing modes come in near-equal pairs. For this box (205 x 105 mm,
    the floating box case's tank) the eigenvectors of one such pair, at
    0.127 s, came out nearly parallel: solving for the release's shares
    gave them +-1.5e9 and made 0.127 s "the mode excited most". The shares
    must stay whole: each within [-1, 1], summing to 1, and the heave period
    that of a box 5 mm smaller."""
    def floating(length_m, height_m=0.105, tank_m=1.2, water_m=0.25):
        # the box released at 0.4 of its height in 0.25 m of water, as the
        # floating box case: the still level with it floating at 0.5
        level = water_m + length_m * (0.5 - 0.4) * height_m / tank_m
        return tank_modes(Tank(length_m=tank_m, water_depth_m=level), grid_spacing_m=0.05 * height_m,
                          box=FloatingBox(length_m=length_m, height_m=height_m, relative_density=0.5))

    modes = floating(0.205)
    assert np.abs(modes.heave_response).max() <= 1.0
    assert modes.heave_response.sum() == pytest.approx(1.0, abs=0.01)
    assert modes.heave_period_s() == pytest.approx(floating(0.2).heave_period_s(), rel=0.005)


@pytest.mark.parametrize("tank_change, box_change, message", [
    ({}, dict(relative_density=1.2), "does not float"),
    ({}, dict(length_m=0.2), "inside the tank"),
    (dict(water_depth_m=0.015), {}, "reaches the floor"),
    (dict(width_m=0.14), {}, "both need width_m"),
    ({}, {}, "grid_spacing_m must be > 0"),
])
def test_a_tank_that_cannot_float_its_box_is_refused_by_name(tank_change, box_change, message):
    tank = Tank(**{**dict(length_m=0.15, water_depth_m=0.052), **tank_change})
    box = FloatingBox(**{**dict(length_m=0.049, height_m=0.024, relative_density=0.8), **box_change})
    spacing = 0.0 if message.startswith("grid") else 0.004
    with pytest.raises(ConfigError, match=message):
        tank_modes(tank, grid_spacing_m=spacing, box=box)


def test_a_noisy_decaying_swing_has_its_period_and_alternating_turns():
    t = np.linspace(0.0, 1.5, 751)
    noise = np.random.default_rng(3).normal(0.0, 1e-4, t.size)
    y = 0.04 + 0.005 * np.exp(-t) * np.sin(2 * np.pi * t / 0.37) + noise
    turns = swing_turns(t, y, least_swing=0.001)
    assert [kind for _, _, kind in turns] == [1, -1] * (len(turns) // 2) + [1] * (len(turns) % 2)
    assert len(turns) == 8
    assert swing_period(turns) == pytest.approx(0.37, rel=0.02)
    # the first crest of a sine from its mean lies a quarter period in
    assert turns[0][0] == pytest.approx(0.37 / 4, abs=0.01)


def test_noise_smaller_than_the_least_swing_makes_no_turns_and_no_period():
    t = np.linspace(0.0, 1.0, 501)
    y = 0.04 + np.random.default_rng(4).normal(0.0, 1e-4, t.size)
    assert swing_turns(t, y, least_swing=0.002) == []
    assert math.isnan(swing_period(swing_turns(t, y, least_swing=0.002)))
