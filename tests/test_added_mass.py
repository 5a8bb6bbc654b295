"""The impulsive added mass of a box under water (fsi.validation.potential_flow) and
the energy bound it puts on a light box's rise: against the potential-flow
added mass of a square, the squeeze flow under a plate near the floor, and
the bound's own energy balance. And the energy checks that the validation
cases put on motions, their experiments' included."""
import math

import numpy as np
import pytest

from fsi.config import ConfigError
from fsi.validation.potential_flow import FloatingBox, Tank, rise_speed_bound_m_s, submerged_heave_added_mass_kg

RHO, G = 1000.0, 9.81


def test_a_submerged_square_far_from_walls_carries_the_added_mass_of_a_square():
    # a square of side D in unbounded fluid: M = 1.188 rho D^2 (Patton 1965;
    # Newman, "Marine Hydrodynamics", 4.13). 10 D from the walls, the floor
    # and the surface, whose effects are of order (D / distance)^2.
    side = 0.05
    tank = Tank(length_m=1.0, water_depth_m=0.6)
    square = FloatingBox(length_m=side, height_m=side, relative_density=0.5)
    coarse, fine = (submerged_heave_added_mass_kg(tank, square, 0.3 - side / 2, side / cells) / (RHO * side ** 2)
                    for cells in (10, 20))
    assert fine == pytest.approx(1.188, rel=0.03)
    assert abs(fine - 1.188) < abs(coarse - 1.188)


def test_the_water_squeezed_from_under_a_plate_near_the_floor_is_the_lubrication_flows():
    # a plate of length L at a gap g over the floor: the water under it
    # flows out at u = U x / g, kinetic energy rho U^2 L^3 / (24 g), so
    # M = rho L^3 / (12 g) plus the outer flow's share, which hardly changes
    # between gaps of 1 and 2 mm. Lubrication theory holds to order g / L,
    # and the plate's edges add an end correction of order g.
    length = 0.2
    tank = Tank(length_m=1.2, water_depth_m=0.3)
    plate = FloatingBox(length_m=length, height_m=0.01, relative_density=0.5)
    near, far = (submerged_heave_added_mass_kg(tank, plate, gap, grid_spacing_m=0.002) for gap in (0.001, 0.002))
    squeeze = RHO * length ** 3 / 12 * (1 / 0.001 - 1 / 0.002)
    assert near - far == pytest.approx(squeeze, rel=0.05)


def test_the_rise_speed_bound_spends_the_released_buoyancy_on_the_box_and_its_added_mass():
    tank = Tank(length_m=0.15, water_depth_m=0.052)
    block = FloatingBox(length_m=0.049, height_m=0.024, relative_density=0.8)
    heights = np.array([0.002, 0.004, 0.012, 0.02])
    bound = rise_speed_bound_m_s(tank, block, start_bottom_m=0.004, bottom_heights_m=heights, grid_spacing_m=0.002)
    assert bound[0] == 0.0 and bound[1] == 0.0       # at or below the start the box has not moved
    volume = 0.049 * 0.024
    for bottom, speed in zip(heights[2:], bound[2:]):
        added = submerged_heave_added_mass_kg(tank, block, bottom, grid_spacing_m=0.002)
        kinetic = 0.5 * (0.8 * RHO * volume + added) * speed ** 2
        assert kinetic == pytest.approx(0.2 * RHO * G * volume * (bottom - 0.004), rel=1e-9)
    # the added mass falls as the box leaves the floor, so the bound grows
    # faster than free fall's sqrt of the height
    assert bound[3] / bound[2] > math.sqrt((0.02 - 0.004) / (0.012 - 0.004))


@pytest.mark.parametrize("bottom_m, density, message", [
    (0.0, 0.8, "above the floor"),
    (0.03, 0.8, "under the surface"),
    (0.01, 1.2, "does not rise"),
])
def test_a_box_that_is_not_under_water_or_does_not_rise_is_refused_by_name(bottom_m, density, message):
    tank = Tank(length_m=0.15, water_depth_m=0.052)
    block = FloatingBox(length_m=0.049, height_m=0.024, relative_density=density)
    with pytest.raises(ConfigError, match=message):
        if density < 1.0:
            submerged_heave_added_mass_kg(tank, block, bottom_m, grid_spacing_m=0.004)
        else:
            rise_speed_bound_m_s(tank, block, start_bottom_m=0.0, bottom_heights_m=[bottom_m], grid_spacing_m=0.004)


def test_a_rise_along_the_energy_bound_reads_one_and_a_faster_one_reads_its_speed_up():
    from types import SimpleNamespace

    from fsi.validation import get_case

    section = get_case("buoyant_block_rising", dim=2)
    case = SimpleNamespace(parameters=SimpleNamespace(dim=2, reference_density_kg_m3=RHO))
    tank = Tank(length_m=0.15, water_depth_m=0.052)
    block = FloatingBox(length_m=0.049, height_m=0.024, relative_density=section.config.block_density_kg_m3 / RHO)
    # the fastest rise from a 2 mm gap: dt = dz / U_max(z), then surfaced and back under
    bottom = np.linspace(0.0025, 0.027, 60)
    speed = rise_speed_bound_m_s(tank, block, 0.002, bottom, grid_spacing_m=0.0015)
    t = np.concatenate([[0.0], np.cumsum(np.diff(bottom) * 0.5 * (1 / speed[1:] + 1 / speed[:-1]))]) + 0.05
    t = np.concatenate([[0.0], t, t[-1] + [0.01, 0.02]])
    y = np.concatenate([[0.002], bottom, [0.030, 0.010]]) + 0.012
    assert section.speed_over_energy_bound(t, y, case) == pytest.approx(1.0, abs=0.03)
    assert section.speed_over_energy_bound(t / 1.3, y, case) == pytest.approx(1.3, abs=0.04)


def test_no_body_enters_water_faster_than_it_would_fall_in_air():
    from fsi.validation import get_case

    entry = get_case("cylinder_entry")
    # Greenhow & Lin's half-buoyant cylinder slows as it enters; the
    # neutrally buoyant one's digitised samples cover 0.49 D in 9 ms,
    # 5.9 m/s against free fall's 3.4 m/s from the entry speed of 2.955
    assert entry.data_speed_over_free_fall(500.0) < 1.0
    assert entry.data_speed_over_free_fall(1000.0) == pytest.approx(5.94 / 3.44, rel=0.01)
