"""A case that is a 3D extrusion of a 2D section runs as that section when
asked; a case that is not refuses, naming the dimensions it has."""
import numpy as np
import pytest

from fsi.config import ConfigError
from fsi.validation import get_case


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
