"""The GPU path (numba-cuda): a case's particles stepped in device memory
by CUDA kernels that call the same physics as the CPU path
(fsi.sph.gpu.stepper, fsi.sph.gpu.kernels, fsi.sph.gpu.particle_rates).
Chosen with `--device gpu` (`fsi run`, `fsi bench`) or
`Simulation(case, device="gpu")`. numba-cuda is an optional dependency
(`pip install "fsi[gpu]"`); `NUMBA_ENABLE_CUDASIM=1` runs the kernels in
Numba's CUDA simulator on the CPU, as the tests do."""
from __future__ import annotations

from fsi.config import ConfigError

DEVICES = ("cpu", "gpu")


def require_cuda():
    """numba.cuda, with a GPU or the simulator behind it; else a ConfigError
    saying what is missing."""
    try:
        from numba import cuda
    except ImportError as error:          # pragma: no cover - depends on the install
        raise ConfigError(f"--device gpu needs numba-cuda (pip install \"fsi[gpu]\"): {error}") from None
    if not cuda.is_available():
        raise ConfigError("--device gpu: no CUDA GPU is available to numba-cuda (numba.cuda.is_available() is "
                          "False); NUMBA_ENABLE_CUDASIM=1 runs the GPU path in Numba's CUDA simulator instead, "
                          "slowly")
    return cuda


def check_device(device: str) -> str:
    if device not in DEVICES:
        raise ConfigError(f"unknown device {device!r}; choose from {', '.join(DEVICES)}")
    return device
