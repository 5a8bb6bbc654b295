"""Incident and reflected regular waves from two gauges (Goda & Suzuki
1976, "Estimation of incident and reflected waves in random wave
experiments", Proc. 15th ICCE, 828-845): the reflection of a structure, a
damping zone or a paddle, from the elevation series of two gauges a known
distance apart (best a quarter wavelength: the method is singular where
k dx is a multiple of pi)."""
from __future__ import annotations

import numpy as np


def incident_and_reflected(t: np.ndarray, elevation_1: np.ndarray, elevation_2: np.ndarray, omega: float,
                           k: float, x_1: float, x_2: float) -> tuple[complex, complex]:
    """(a_I, a_R), the complex amplitudes of the +x and -x waves at x = 0, from
    two gauges at x_1 and x_2 [m] (Goda & Suzuki 1976): each series fitted as
    A cos(ωt) + B sin(ωt) + C by least squares, Z = A - iB, then
    Z_j = a_I e^{-ikx_j} + a_R e^{ikx_j} solved."""
    basis = np.stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)], axis=1)
    amplitudes = []
    for series in (elevation_1, elevation_2):
        (a, b, _), *_ = np.linalg.lstsq(basis, series, rcond=None)
        amplitudes.append(a - 1j * b)
    system = np.array([[np.exp(-1j * k * x_1), np.exp(1j * k * x_1)],
                       [np.exp(-1j * k * x_2), np.exp(1j * k * x_2)]])
    incident, reflected = np.linalg.solve(system, np.array(amplitudes))
    return complex(incident), complex(reflected)


def reflection_two_gauges(t, elevation_1, elevation_2, omega, k, x_1, x_2) -> tuple[float, float, float]:
    """(reflection, |a_I|, |a_R|) by incident_and_reflected."""
    incident, reflected = incident_and_reflected(t, elevation_1, elevation_2, omega, k, x_1, x_2)
    return float(abs(reflected) / abs(incident)), float(abs(incident)), float(abs(reflected))
