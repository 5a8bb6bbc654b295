"""Kernel specification: normalisation, gradient consistency and symmetry."""
import numpy as np
import pytest
from scipy import integrate

from fsi.build.boxes import lattice
from fsi.config import KernelName
from fsi.sph.kernels import kernel_gradients, kernel_values

KERNELS = [KernelName.CUBIC_SPLINE, KernelName.WENDLAND_C2]


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_continuous_integral_is_one(kernel, dim):
    """alpha_D is right: the integral of W over its support is 1."""
    h = 0.37
    shell = 2 * np.pi if dim == 2 else 4 * np.pi
    power = dim - 1
    value, _ = integrate.quad(lambda r: kernel_values(np.array([r]), h, kernel, dim)[0] * shell * r ** power,
                              0, 2 * h, points=[h], epsabs=1e-12)
    assert value == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_lattice_sum_of_w_v_is_one(kernel, dim):
    """sum_b W_ab V_b = 1 within 1e-3 on a lattice fine against h (h = 2.5 dp)."""
    dp = 0.1
    h = 2.5 * dp
    points = lattice((-1, -1, -1), (1, 1, 1), dp, dim)
    centre = points[np.argmin(np.linalg.norm(points, axis=1))]
    r = np.linalg.norm(points - centre, axis=1)
    assert np.sum(kernel_values(r, h, kernel, dim)) * dp ** dim == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_is_derivative_of_value(kernel, dim):
    h = 0.2
    rng = np.random.default_rng(1)
    for r in rng.uniform(0.01, 1.99, 25) * h:
        direction = rng.normal(size=3)
        if dim == 2:
            direction[1] = 0
        direction /= np.linalg.norm(direction)
        eps = 1e-7
        numeric = (kernel_values(np.array([r + eps]), h, kernel, dim)[0]
                   - kernel_values(np.array([r - eps]), h, kernel, dim)[0]) / (2 * eps)
        analytic = kernel_gradients(r * direction, h, kernel, dim)[0]
        np.testing.assert_allclose(analytic, numeric * direction, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_antisymmetry_and_zero_sum(kernel, dim):
    """grad_a W_ab = -grad_b W_ba, and sum_b V_b grad_a W_ab = 0 inside a lattice."""
    dp = 0.1
    h = np.sqrt(dim) * dp
    rng = np.random.default_rng(2)
    rij = rng.uniform(-2 * h, 2 * h, size=(50, 3))
    if dim == 2:
        rij[:, 1] = 0
    np.testing.assert_allclose(kernel_gradients(rij, h, kernel, dim), -kernel_gradients(-rij, h, kernel, dim))
    points = lattice((-1, -1, -1), (1, 1, 1), dp, dim)
    centre = points[np.argmin(np.linalg.norm(points, axis=1))]
    separation = centre - points
    total = kernel_gradients(separation, h, kernel, dim).sum(axis=0) * dp ** dim
    np.testing.assert_allclose(total, 0.0, atol=1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_vanishes_at_support(kernel):
    h = 0.1
    values = kernel_values(np.array([2 * h, 2.5 * h]), h, kernel, 2)
    np.testing.assert_allclose(values, 0.0, atol=1e-14)
