"""Incident and reflected regular waves from two gauges (Goda & Suzuki
1976, "Estimation of incident and reflected waves in random wave
experiments", Proc. 15th ICCE, 828-845): the reflection of a structure, a
damping zone or a paddle, from the elevation series of two gauges a known
distance apart (best a quarter wavelength: the method is singular where
k dx is a multiple of pi). From three or more gauges (a flume's reflection
array), the same equations solved by least squares (Mansard & Funke 1980,
"The measurement of incident and reflected spectra using a least squares
method", Proc. 17th ICCE, 154-172), which is not singular where one pair is."""
from __future__ import annotations

import numpy as np


def harmonic_fit(t: np.ndarray, series: np.ndarray, omega: float) -> tuple[float, complex]:
    """(C, Z): the least-squares A cos(ωt) + B sin(ωt) + C of a series and its
    complex amplitude Z = A - iB, so that the series' first harmonic is
    |Z| cos(ωt + arg Z)."""
    basis = np.stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)], axis=1)
    (a, b, mean), *_ = np.linalg.lstsq(basis, series, rcond=None)
    return float(mean), complex(a - 1j * b)


def incident_and_reflected(t: np.ndarray, elevation_1: np.ndarray, elevation_2: np.ndarray, omega: float,
                           k: float, x_1: float, x_2: float) -> tuple[complex, complex]:
    """(a_I, a_R), the complex amplitudes of the +x and -x waves at x = 0, from
    two gauges at x_1 and x_2 [m] (Goda & Suzuki 1976): each series fitted by
    harmonic_fit, then Z_j = a_I e^{-ikx_j} + a_R e^{ikx_j} solved."""
    return incident_and_reflected_array(t, np.array([elevation_1, elevation_2]), omega, k, np.array([x_1, x_2]))


def reflection_two_gauges(t, elevation_1, elevation_2, omega, k, x_1, x_2) -> tuple[float, float, float]:
    """(reflection, |a_I|, |a_R|) by incident_and_reflected."""
    incident, reflected = incident_and_reflected(t, elevation_1, elevation_2, omega, k, x_1, x_2)
    return float(abs(reflected) / abs(incident)), float(abs(incident)), float(abs(reflected))


def incident_and_reflected_array(t: np.ndarray, elevations: np.ndarray, omega: float, k: float,
                                 x: np.ndarray) -> tuple[complex, complex]:
    """(a_I, a_R) at x = 0 as incident_and_reflected, from G >= 2 gauges at
    x (G,) [m] with elevations (G, T) [m], by least squares over the gauges
    (Mansard & Funke 1980; for two gauges the exact solution)."""
    x = np.asarray(x, dtype=float)
    amplitudes = np.array([harmonic_fit(t, series, omega)[1] for series in np.asarray(elevations, dtype=float)])
    system = np.stack([np.exp(-1j * k * x), np.exp(1j * k * x)], axis=1)
    (incident, reflected), *_ = np.linalg.lstsq(system, amplitudes, rcond=None)
    return complex(incident), complex(reflected)
