"""A pressure probe interpolates the particle pressures (Shepard-normalised SPH)."""
import numpy as np

from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.run.probes import pressure_at
from fsi.system import Simulation


def test_probe_reads_the_hydrostatic_pressure_and_zero_in_air():
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.6, 0, 0.4)).add_tank((0, 0, 0), (0.6, 0, 0.6)).build("t")
    simulation = Simulation(case)
    points = np.array([[0.3, 0, 0.05], [0.3, 0, 0.2], [0.1, 0, 0.3], [0.3, 0, 0.55]])
    measured = pressure_at(points, simulation)
    expected = 1000 * 9.81 * np.clip(0.4 - points[:, 2], 0, None)
    np.testing.assert_allclose(measured[:3], expected[:3], rtol=0.01)
    assert measured[3] == 0.0            # no fluid within 2h: dry


def test_a_sparsely_reached_point_is_not_normalised_up():
    """Two particles within reach of the point: the kernel sum is far below
    0.5, so the reading is the plain sum, well below their own pressure."""
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0, gravity_m_s2=(0, 0, 0))
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.04, 0, 0.02)).build("pair", hydrostatic=False)
    case.state.density[:] = 1010.0
    simulation = Simulation(case)
    own = 20.0 ** 2 * 1000 / 7 * ((1010 / 1000) ** 7 - 1)
    reading = pressure_at(np.array([[0.02, 0, 0.01]]), simulation)[0]
    assert 0 < reading < 0.5 * own
