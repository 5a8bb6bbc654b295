"""A case that is a 3D extrusion of a 2D section runs as that section when
asked; a case that is not refuses, naming the dimensions it has."""
import numpy as np
import pytest

from fsi.config import ConfigError
from fsi.validation import get_case
from fsi.validation.qiu2017 import mass_on_top


def test_the_3d_dam_break_runs_as_its_2d_section():
    three = get_case("dambreak3d")
    two = get_case("dambreak3d", dim=2)
    dp = three.default_dp()
    section, extruded = two.build(dp), three.build(dp)
    assert section.parameters.dim == 2 and extruded.parameters.dim == 3
    assert np.all(section.state.position[:, 1] == 0.0)
    # the same column in x-z: the extrusion holds W / dp copies of the section's fluid
    copies = round(three.config.channel_width_m / dp)
    assert extruded.fluid_count == copies * section.fluid_count
    result = two.run()
    assert result.dim == 2 and result.status == "completed"
    # the channel flow is 2D-like: the section meets the 3D case's front target
    assert result.metrics["front_error"] <= 0.15


def test_a_case_without_that_dimension_is_refused():
    with pytest.raises(ConfigError, match="runs in 2D only, not 3D"):
        get_case("dambreak2d", dim=3)


def test_the_rising_block_is_the_experiments_3d_block_with_a_2d_section_on_request():
    three = get_case("buoyant_block_rising")
    two = get_case("buoyant_block_rising", dim=2)
    block, section = three.build(three.default_dp()).bodies[0], two.build(two.default_dp()).bodies[0]
    c = three.config
    # 49 x 48 x 24 mm at 800.52 kg/m^3; the section's mass is per metre of depth
    assert np.isclose(block.mass.mass_kg, c.block_density_kg_m3 * c.block_width_m * c.block_depth_m * c.block_height_m)
    assert np.isclose(section.mass.mass_kg, c.block_density_kg_m3 * c.block_width_m * c.block_height_m)
    # each starts with water under it: a gap of start_gap_m, or one dp where that is more
    for case, body in ((three, block), (two, section)):
        gap = max(c.start_gap_m, case.default_dp())
        assert np.isclose(body.mass.centre_of_mass_m[2], c.start_centre_height_m + gap)
    with pytest.raises(ConfigError, match="runs in 2D only, not 3D"):
        get_case("block_sinking", dim=3)


def test_the_water_on_a_tilted_blocks_top_is_what_lies_over_its_face_within_the_layer():
    # a 40 x 30 x 20 mm block centred at (0, 0, 0.1) m, turned 30 degrees about y
    angle = np.radians(30.0)
    orientation = np.array([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0])
    half = np.array([0.02, 0.015, 0.01])
    normal, along = np.array([np.sin(angle), 0.0, np.cos(angle)]), np.array([np.cos(angle), 0.0, -np.sin(angle)])
    centre = np.array([0.0, 0.0, 0.1])
    on_face = centre + (half[2] + 0.002) * normal                 # 2 mm over the face's middle
    position = np.array([
        on_face,                                                  # counted
        on_face + 0.018 * along + np.array([0.0, 0.014, 0.0]),    # over the face, near its corner: counted
        on_face + 0.022 * along,                                  # beyond its x edge
        on_face + np.array([0.0, 0.016, 0.0]),                    # beyond its y edge
        centre + (half[2] + 0.006) * normal,                      # above the 5 mm layer
        centre + (half[2] - 0.002) * normal,                      # inside the block
        on_face,                                                  # over the face, but a wall particle
        # 12 mm straight up: 10.4 mm along the turned block's normal, 6 mm along its x: over the face
        centre + np.array([0.0, 0.0, half[2] + 0.002]),
    ])
    mass = np.array([1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0])
    fluid = np.array([True, True, True, True, True, True, False, True])
    expected = 1.0 + 2.0 + 128.0
    assert mass_on_top(position, mass, fluid, centre, orientation, half, 0.005) == pytest.approx(expected)
    # a 2D section: the y extent is not tested
    section = half * np.array([1.0, 0.0, 1.0])
    assert mass_on_top(position, mass, fluid, centre, orientation, section, 0.005) == pytest.approx(expected + 8.0)
