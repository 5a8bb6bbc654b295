"""What inlets and outlets (fsi.sph.open_boundary) add to a step, two ways
in one process: the open_channel2d case run with its open boundaries and,
alternating with it, the same case with its buffer particles left standing
(equal particles, nothing imposed, moved or converted; its flow slows, so
its pairs drift from the open run's); and within the open run, the share of
its wall time spent imposing, moving and converting the buffers (the
Simulation's open_boundaries phase), step / (step - that share) the ratio
it stands for. `fsi bench --open-boundaries` prints both."""
from __future__ import annotations

import time

import numpy as np


def _simulation(dp: float, open_boundaries: bool):
    from fsi.system import Simulation
    from fsi.validation.open_channel import OpenChannel2D
    case = OpenChannel2D().build(dp)
    if not open_boundaries:
        case.open_boundaries = []          # the buffers stay where they are built, as walls of fixed density
    return Simulation(case)


#: the channel's particle spacings [m]: about 900, 2,900 and 10,600 particles
SPACINGS_M = (0.01, 0.005, 0.0025)


def open_boundary_cost(dp: float = 0.01, steps: int = 1000, rounds: int = 3) -> dict:
    """Seconds per step with and without open boundaries, each the fastest
    of `rounds` interleaved runs of `steps` steps (compilation before)."""
    runs = {True: _simulation(dp, True), False: _simulation(dp, False)}
    for simulation in runs.values():          # compile, and leave the start's transient
        for _ in range(50):
            simulation.step()
    best = {True: np.inf, False: np.inf}
    share = np.inf
    for _ in range(rounds):
        for key, simulation in runs.items():
            simulation.timings = type(simulation.timings)()
            start = time.perf_counter()
            for _ in range(steps):
                simulation.step()
            wall = time.perf_counter() - start
            best[key] = min(best[key], wall / steps)
            if key:
                share = min(share, simulation.timings.open_boundaries / wall)
    state = runs[True].state
    fluid = int(state.fluid.sum())
    return {"case": "open_channel2d", "dp_m": dp, "particles": state.count, "fluid_particles": fluid,
            "steps": steps, "rounds": rounds,
            "seconds_per_step_open": best[True], "seconds_per_step_standing": best[False],
            "ratio": best[True] / best[False],
            "open_boundary_share": share, "ratio_in_run": 1.0 / (1.0 - share),
            "fluid_particle_steps_per_s_open": fluid / best[True],
            "particle_steps_per_s_open": state.count / best[True]}


def print_open_boundary_cost(result: dict, file=None) -> None:
    print(f"{result['case']} at dp = {result['dp_m']} m, {result['particles']} particles "
          f"({result['fluid_particles']} fluid), best of {result['rounds']} x {result['steps']} steps:\n"
          f"  with open boundaries   {result['seconds_per_step_open'] * 1e3:.3f} ms/step "
          f"({result['fluid_particle_steps_per_s_open']:.3g} fluid particle-steps/s, "
          f"{result['particle_steps_per_s_open']:.3g} particle-steps/s)\n"
          f"  buffers left standing  {result['seconds_per_step_standing'] * 1e3:.3f} ms/step\n"
          f"  ratio {result['ratio']:.3f}\n"
          f"  in the open run: {100 * result['open_boundary_share']:.1f} % of the wall time in the open boundaries, "
          f"ratio {result['ratio_in_run']:.3f}", file=file)
