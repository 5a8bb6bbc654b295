"""The GPU path (fsi.sph.gpu): its per-particle rates against the CPU's
fused pair loop, and its CUDA kernels in Numba's simulator
(NUMBA_ENABLE_CUDASIM=1, in a process of its own: Numba reads the switch
when it is imported) against the CPU path's rates and steps. Nothing here
needs a GPU."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, DensityDiffusion, SPHParameters
from fsi.sph.gpu.reference import all_particle_rates
from fsi.sph.gpu.stepper import unsupported_features
from fsi.sph.groups import GridArrays, PairConstants, ParticleArrays, RateArrays
from fsi.sph.neighbors import CellList
from fsi.sph.particles import SINGLE_ROUNDOFF, ParticleKind
from fsi.sph.rates import FluidRates

FLUID = int(ParticleKind.FLUID)


def small_tank(dim: int, **changes):
    """A column in a tank, stirred so that every term acts (viscosity where
    pairs approach, XSPH, diffusion)."""
    options = dict(dim=dim, particle_spacing_m=0.02, sound_speed_m_s=20.0,
                   density_diffusion=DensityDiffusion.FOURTAKAS, laminar_viscosity_m2_s=1e-4)
    options.update(changes)
    builder = CaseBuilder(SPHParameters(**options))
    depth = 0.1 if dim == 3 else 0.0
    builder.add_fluid_block((0, 0, 0), (0.12, depth, 0.1)).add_tank((0, 0, 0), (0.2, depth, 0.16))
    case = builder.build(f"small tank {dim}D")
    rng = np.random.default_rng(3)
    state = case.state
    fluid = state.kind == FLUID
    state.velocity[fluid] = rng.normal(0.0, 0.05, (int(fluid.sum()), 3))
    if dim == 2:
        state.velocity[:, 1] = 0.0
    state.density[:] += rng.normal(0.0, 0.5, state.count).astype(np.float32)
    return case


@pytest.mark.parametrize("dim", [2, 3])
def test_the_gpu_paths_particle_rates_are_the_cpu_loops_to_round_off(dim):
    """Every rate of every particle: each pair taken from both sides (the
    device) against each pair once into both rows (the CPU)."""
    case = small_tank(dim)
    state, p = case.state, case.parameters
    cpu = FluidRates(p)(state, CellList.build(state.position, p.support_radius_m, state.kind, 2 if dim == 3 else 1))
    cells = CellList.build(state.position, p.support_radius_m, state.kind, 1)
    n = state.count
    got = RateArrays(np.zeros((n, 3), np.float32), np.zeros(n, np.float32), np.zeros((n, 3), np.float32),
                     np.zeros(n, np.float32), np.zeros((0, 3), np.float32))
    constants = PairConstants.from_parameters(p)
    all_particle_rates(ParticleArrays.of(state), GridArrays.of(cells), constants, constants.laminar_nu,
                       constants.diffusion_id, got)
    neighbours = 60 if dim == 3 else 25
    for name in ("acceleration", "density_rate", "xsph_velocity"):
        reference = getattr(cpu, name)
        scale = np.abs(reference).max()
        assert scale > 0
        np.testing.assert_allclose(getattr(got, name), reference, rtol=0,
                                   atol=(neighbours + 1) * SINGLE_ROUNDOFF * scale, err_msg=name)
    fluid = state.kind == FLUID
    np.testing.assert_allclose(got.signal_speed[fluid], cpu.signal_speed[fluid], rtol=1e-5)


def test_what_the_gpu_path_does_not_run_is_named():
    case = small_tank(2, wall_treatment="mdbc", shifting_coefficient=1.0)
    missing = unsupported_features(case)
    assert any("mdbc" in item for item in missing) and "particle shifting" in missing
    assert unsupported_features(small_tank(2)) == []


def test_an_unknown_device_is_a_clear_error():
    from fsi.system import Simulation
    with pytest.raises(ConfigError, match="unknown device 'tpu'"):
        Simulation(small_tank(2), device="tpu")


SIMULATED = r"""
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_gpu_path import small_tank
from fsi.sph.gpu.stepper import DeviceStepper
from fsi.sph.neighbors import CellList
from fsi.sph.rates import FluidRates, Rates
from fsi.system import Simulation

out = {}
for dim in (2, 3):
    case = small_tank(dim, shepard_every_steps=2)
    state, p = case.state, case.parameters
    device = DeviceStepper(case)
    device.evaluate()
    got = Rates.empty(state.count, bodies=False)
    device.rates_to(got)
    cpu = FluidRates(p)(state, CellList.build(state.position, p.support_radius_m, state.kind))
    fluid = state.kind == 0
    rates = {}
    for name in ("acceleration", "density_rate", "xsph_velocity"):
        reference = getattr(cpu, name)
        rates[name] = float(np.abs(getattr(got, name) - reference).max() / np.abs(reference).max())
    rates["signal_speed"] = float(np.abs(got.signal_speed[fluid] / cpu.signal_speed[fluid] - 1).max())
    host = Simulation(small_tank(dim, shepard_every_steps=2))
    on_device = Simulation(small_tank(dim, shepard_every_steps=2), device="gpu")
    for _ in range(3):
        host.step()
        on_device.step()
    # the CPU re-sorts its rows by cell; compare particle by particle
    a, b = np.argsort(host.state.identity), np.argsort(on_device.state.identity)
    start = small_tank(dim).state
    moved = np.abs(host.state.position[a] - start.position[np.argsort(start.identity)]).max()
    out[dim] = {"rates": rates, "time_s": [host.time_s, on_device.time_s],
                "position": float(np.abs(on_device.state.position[b] - host.state.position[a]).max()),
                "moved": float(moved),
                "density": float(np.abs(on_device.state.density[b] - host.state.density[a]).max()),
                "velocity": float(np.abs(on_device.state.velocity[b] - host.state.velocity[a]).max()),
                "speed": float(np.abs(host.state.velocity).max())}
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def simulated():
    """The comparisons, run once in Numba's CUDA simulator."""
    pytest.importorskip("numba.cuda")
    environment = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    process = subprocess.run([sys.executable, "-c", SIMULATED, os.path.dirname(__file__)], capture_output=True,
                             text=True, env=environment, timeout=600)
    assert process.returncode == 0, process.stderr[-3000:]
    return {int(dim): figures for dim, figures in json.loads(process.stdout.strip().splitlines()[-1]).items()}


@pytest.mark.parametrize("dim", [2, 3])
def test_the_cuda_kernels_give_the_cpu_paths_rates_in_the_simulator(simulated, dim):
    rates = simulated[dim]["rates"]
    for name in ("acceleration", "density_rate", "xsph_velocity"):
        assert rates[name] < 100 * SINGLE_ROUNDOFF, name
    assert rates["signal_speed"] < 1e-5


@pytest.mark.parametrize("dim", [2, 3])
def test_three_gpu_steps_with_a_shepard_filter_follow_the_cpu_paths_in_the_simulator(simulated, dim):
    """Grid, rates, time step, Verlet (its Euler start and leapfrog) and the
    Shepard filter of step 2: the same trajectory to round-off."""
    figures = simulated[dim]
    host_time, device_time = figures["time_s"]
    assert device_time == pytest.approx(host_time, rel=1e-5)
    assert figures["moved"] > 1e-5
    assert figures["position"] < 1e-4 * figures["moved"]
    assert figures["density"] < 1e-3                      # kg/m^3, against 1000
    assert figures["velocity"] < 1e-4 * figures["speed"]
