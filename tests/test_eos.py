"""Tait equation of state (seed Eq. 8)."""
import numpy as np
import pytest

from fsi.config import SPHParameters
from fsi.sph.terms.eos import density_from_pressure, pressure, sound_speed, tait_pressure


def test_round_trip_and_b():
    p = SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=30.0)
    assert p.tait_b_pa == pytest.approx(30.0 ** 2 * 1000 / 7)
    pressures = np.linspace(-2e4, 5e4, 11)
    density = density_from_pressure(pressures, 1000.0, p.tait_b_pa, 7.0)
    np.testing.assert_allclose(pressure(density, 1000.0, p.tait_b_pa, 7.0), pressures, atol=1e-7)


def test_sound_speed_is_derivative_of_pressure():
    b = 30.0 ** 2 * 1000 / 7
    density = np.array([990.0, 1000.0, 1020.0])
    # the pair loop's own (gamma = 7 by multiplication) against the NumPy helper's power
    p_out = np.array([tait_pressure(rho, 1000.0, b, 7.0) for rho in density])
    np.testing.assert_allclose(p_out, pressure(density, 1000.0, b, 7.0), rtol=1e-12, atol=1e-9)
    c_out = np.array([sound_speed(rho, 1000.0, 30.0, 7.0) for rho in density])
    eps = 1e-4
    dp_drho = (pressure(density + eps, 1000.0, b, 7.0) - pressure(density - eps, 1000.0, b, 7.0)) / (2 * eps)
    np.testing.assert_allclose(c_out, np.sqrt(dp_drho), rtol=1e-6)
    assert p_out[1] == 0.0 and c_out[1] == pytest.approx(30.0)


def test_sound_speed_for_another_gamma():
    # c = c0 (rho / rho0)^((gamma - 1) / 2): gamma = 5 gives the square of the ratio
    assert sound_speed(1020.0, 1000.0, 30.0, 5.0) == pytest.approx(30.0 * 1.02 ** 2)
    assert tait_pressure(1020.0, 1000.0, 2.0e5, 5.0) == pytest.approx(2.0e5 * (1.02 ** 5 - 1.0))
