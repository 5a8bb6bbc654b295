"""What walls cost: dambreak_obstacle3d's water column stepped alone, in
the tank's walls 1, 2 and 4 layers deep, and as the whole case (tank and
building), in one process, in rounds, the time per step of each printed
(docs/performance.md, Known deviations). The fluid falls freely where it
has no walls; over the few steps timed its pairs barely change.

    python -m fsi.workflows.bench.wall_cost [SIZE] [ROUNDS] [STEPS]
"""
from __future__ import annotations

import sys
import time

from fsi.workflows.bench import BENCH_CASES, obstacle_builder


def variants(size: str) -> list:
    """(label, case): the column alone, in walls of 1, 2 and 4 layers, and the whole case."""
    dp = BENCH_CASES["dambreak_obstacle3d"].spacing_m[size]
    built = []
    for layers in (0, 1, 2, 4):
        label = f"tank, {layers} layers" if layers else "fluid alone"
        built.append((label, obstacle_builder(dp, tank_layers=layers, building=False).build(label)))
    built.append(("tank and building", obstacle_builder(dp).build("tank and building")))
    return built


def time_per_step(case, steps: int) -> float:
    from fsi.system import Simulation
    simulation = Simulation(case)
    for _ in range(3):                       # the Euler start, and compiles out of the timing
        simulation.step()
    start = time.perf_counter()
    for _ in range(steps):
        simulation.step()
    return (time.perf_counter() - start) / steps


def main(size: str = "large", rounds: int = 2, steps: int = 40) -> None:
    for round_number in range(rounds):
        for label, case in variants(size):        # built anew: a run steps its case's state in place
            seconds = time_per_step(case, steps)
            print(f"round {round_number + 1}  {label:<18}{case.state.count:>9} particles {case.fluid_count:>8} fluid  "
                  f"{seconds * 1e3:8.1f} ms per step  {case.fluid_count / seconds:.3e} fluid particle-steps/s",
                  flush=True)


if __name__ == "__main__":
    arguments = sys.argv[1:]
    main(arguments[0] if arguments else "large", int(arguments[1]) if len(arguments) > 1 else 2,
         int(arguments[2]) if len(arguments) > 2 else 40)
