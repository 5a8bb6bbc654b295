"""Throughput benchmark: the 2D and 3D dam breaks at three sizes each, on 1
and 2 threads, compile time excluded.

Each measurement runs in its own process, so that its peak memory (RSS) is
its own. Per measurement it reports particle-steps per second, time per
step by phase, the peak RSS of the stepping per particle, and the floor
(fsi.workflows.bench.floor: a bare pair loop timed on the same particles) as a ratio.
The 2-thread figure is also quoted against the 1-thread one of the same
invocation.
"""
from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import time
from dataclasses import dataclass

from fsi.build.case import Case, CaseBuilder
from fsi.config import KernelName, SPHParameters, dam_break_sound_speed
from fsi.build.preflight import proc_kib_field_bytes


@dataclass(frozen=True)
class DamBreakBench:
    """A water column at one end of an open tank; every length in m."""

    name: str
    dim: int
    column_m: tuple[float, float, float]     # fluid block x, y, z extents (y ignored in 2D)
    tank_m: tuple[float, float, float]       # tank inner extents, each rounded up to a whole dp
    kernel: KernelName
    smoothing_ratio: float                   # h / dp
    spacing_m: dict                          # size name -> dp [m]


#: the size whose 2-thread figures `fsi bench --json --summary` reports
SUMMARY_SIZE = "medium"

BENCH_CASES = {
    # the DualSPHysics 2D figure: a 1 m x 2 m column in a 4 m tank, Wendland, h = 1.41 dp; about 1.2e4,
    # 2.3e4 (the figure's size) and 1.0e6 particles, so that the sizes span the 1e4-1e6 of the cost's flatness
    "dambreak2d": DamBreakBench("dambreak2d", 2, (1.0, 0.0, 2.0), (4.0, 0.0, 2.5), KernelName.WENDLAND_C2, 1.41,
                                {"small": 1.0 / 70, "medium": 0.01, "large": 1.0 / 700}),
    # the DualSPHysics 3D figure's size (about 1.7e5 particles at medium), cubic spline, h = 1.73 dp (coefh 1)
    "dambreak3d": DamBreakBench("dambreak3d", 3, (0.6, 0.6, 0.6), (1.2, 0.6, 0.64), KernelName.CUBIC_SPLINE, 1.73,
                                {"small": 0.04, "medium": 0.04 / 3, "large": 0.02 / 3}),
}

#: particle-steps per timed measurement: long enough to average out noise
PARTICLE_STEPS_PER_MEASUREMENT = 1.0e7


def build_bench_case(bench: DamBreakBench, size: str = SUMMARY_SIZE) -> Case:
    dp = bench.spacing_m[size]
    p = SPHParameters(dim=bench.dim, particle_spacing_m=dp,
                      sound_speed_m_s=dam_break_sound_speed(bench.column_m[2]),
                      kernel=bench.kernel, smoothing_ratio=bench.smoothing_ratio)
    tank = tuple(math.ceil(extent / dp - 1e-6) * dp for extent in bench.tank_m)
    builder = CaseBuilder(p)
    builder.add_fluid_block((0, 0, 0), bench.column_m)
    builder.add_tank((0, 0, 0), tank)
    return builder.build(f"{bench.name}-{size}")


def _peak_rss_bytes() -> int:
    """Peak resident memory of this process since the last reset."""
    peak = proc_kib_field_bytes("/proc/self/status", "VmHWM")
    return peak if peak is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _file_backed_rss_bytes() -> int | None:
    """Resident pages of mapped files (shared libraries: libllvmlite alone is
    about 68 MiB after Numba's first call), shared with every process that
    maps them and dropped by the kernel under pressure, unlike the heap."""
    return proc_kib_field_bytes("/proc/self/status", "RssFile")


def _reset_peak_rss() -> bool:
    """Start the peak-memory count afresh (Linux: clear_refs 5); False where that is not possible."""
    try:
        with open("/proc/self/clear_refs", "w") as refs:
            refs.write("5")
        return True
    except OSError:
        return False


def measure(name: str, size: str, threads: int, steps: int) -> dict:
    """Run in the current process: compile on the small size, build, then
    time `steps` steps and the floor on the same particles."""
    import numba
    from fsi.system import Simulation
    from fsi.workflows.bench.floor import fluid_pairs, time_floor

    numba.set_num_threads(threads)
    bench = BENCH_CASES[name]
    bench.spacing_m[size]            # an unknown size fails here, before the warm-up compiles anything
    warm_up = Simulation(build_bench_case(bench, "small"))      # first calls compile or load the cache
    for _ in range(warm_up.parameters.shepard_every_steps + 1):   # up to the first Shepard filter
        warm_up.step()
    time_floor(warm_up, 1)
    del warm_up
    baseline_rss = _peak_rss_bytes()
    case = build_bench_case(bench, size)
    simulation = Simulation(case)
    pairs_at_start = fluid_pairs(simulation)      # before the peak memory count: it builds a grid of its own
    build_peak_rss = _peak_rss_bytes()
    peak_was_reset = _reset_peak_rss()
    for _ in range(2):                       # the start-up (Euler) step and one Verlet step, not timed
        simulation.step()
    simulation.timings = type(simulation.timings)()
    start = time.perf_counter()
    for _ in range(steps):
        simulation.step()
    wall = time.perf_counter() - start
    peak_rss = _peak_rss_bytes()
    # No peak of the private part alone exists; the file-backed part does not
    # grow while stepping (no library is loaded), so this is its peak.
    file_backed = _file_backed_rss_bytes()
    peak_private = peak_rss - file_backed if file_backed is not None else math.nan
    particles = case.state.count
    pairs = 0.5 * (pairs_at_start + fluid_pairs(simulation))       # the window's mean, from its two ends
    floor_s = time_floor(simulation, max(3, steps // 10))
    phases = {phase: seconds / steps for phase, seconds in simulation.timings.as_dict().items()}
    phases["other"] = max(wall / steps - sum(phases.values()), 0.0)     # time step, guards, Python
    throughput = particles * steps / wall
    return {"case": name, "size": size, "threads": threads, "dp_m": bench.spacing_m[size],
            "particles": particles, "fluid_particles": case.fluid_count, "steps": steps, "wall_s": wall,
            "particle_steps_per_s": throughput, "time_per_step_s": phases,
            "pairs_per_particle": pairs / particles, "pair_steps_per_s": pairs * steps / wall,
            "floor_particle_steps_per_s": particles / floor_s, "fraction_of_floor": throughput * floor_s / particles,
            "peak_rss_bytes": peak_rss, "bytes_per_particle": peak_rss / particles,
            "bytes_per_particle_above_baseline": (peak_rss - baseline_rss) / particles,
            "private_bytes_per_particle": peak_private / particles, "file_backed_rss_bytes": file_backed,
            "baseline_rss_bytes": baseline_rss, "build_peak_rss_bytes": build_peak_rss,
            "peak_is_stepping_only": peak_was_reset}


def default_steps(name: str, size: str) -> int:
    particles = build_bench_case(BENCH_CASES[name], size).state.count
    return int(min(2000, max(10, PARTICLE_STEPS_PER_MEASUREMENT / particles)))


def run_benchmarks(cases=("dambreak2d", "dambreak3d"), sizes=("small", "medium", "large"), threads=(1, 2),
                   progress=None, repeats: int = 1) -> list[dict]:
    """One subprocess per (case, size, threads) and repeat, after one per
    case that only fills the compile cache; `progress(result)` after each.
    With repeats > 1 the measurements run in interleaved rounds (every case,
    size and thread count once per round), so that a slow spell of a shared
    machine falls on all sizes alike rather than on one, and each row keeps
    its fastest repeat (see best_of_repeats)."""
    for name in cases:
        # compile into Numba's cache first, in a process of its own: a measuring process that
        # compiled would keep LLVM's memory (about 40 B per particle at 1e6 particles)
        _measure_in_subprocess(name, "small", threads[0], 1)
    measurements = []
    for _ in range(repeats):
        for name in cases:
            for size in sizes:
                steps = default_steps(name, size)
                for count in threads:
                    measurements.append(_measure_in_subprocess(name, size, count, steps))
                    if progress is not None:
                        progress(measurements[-1])
    return best_of_repeats(measurements)


def _measure_in_subprocess(name: str, size: str, threads: int, steps: int) -> dict:
    """measure() in a process of its own (`python -m fsi.workflows.bench`); a failed
    one is reported with the end of what it wrote to stderr."""
    process = subprocess.run([sys.executable, "-m", "fsi.workflows.bench", name, size, str(threads), str(steps)],
                             capture_output=True, text=True)
    if process.returncode != 0:
        tail = "\n".join(process.stderr.strip().splitlines()[-8:])
        raise RuntimeError(f"the measurement of {name} {size} on {threads} thread(s) failed "
                           f"(exit status {process.returncode}):\n{tail}")
    return json.loads(process.stdout.strip().splitlines()[-1])


def best_of_repeats(measurements: list[dict]) -> list[dict]:
    """One row per (case, size, threads): its fastest repeat (noise on a
    shared machine only ever adds time, as timeit's documentation argues),
    with the slowest repeat's throughput and the largest peak memory of all
    repeats beside it, so that neither the spread nor a memory peak is hidden."""
    rows = {}
    for m in measurements:
        key = (m["case"], m["size"], m["threads"])
        rows.setdefault(key, []).append(m)
    best = []
    for repeats in rows.values():
        row = dict(max(repeats, key=lambda m: m["particle_steps_per_s"]))
        row["repeats"] = len(repeats)
        row["slowest_particle_steps_per_s"] = min(m["particle_steps_per_s"] for m in repeats)
        for field in ("peak_rss_bytes", "bytes_per_particle", "bytes_per_particle_above_baseline",
                      "private_bytes_per_particle"):
            row[field] = max(m[field] for m in repeats)
        best.append(row)
    return best


PHASES = ("neighbours", "fluid_forces", "integration", "coupling", "output", "open_boundaries", "other")


def print_table(results: list[dict], file=None) -> None:
    file = file or sys.stdout
    baseline = {(r["case"], r["size"]): r["particle_steps_per_s"] for r in results if r["threads"] == 1}
    print(f"{'case':<11}{'size':<7}{'thr':>4}{'particles':>10}{'steps':>6}{'p-steps/s':>11}{'slowest':>10}{'vs 1 thr':>9}"
          f"{'pairs/p':>8}{'pair-st/s':>10}{'floor':>10}{'/floor':>7}{'B/part':>7}{'B/part+':>8}{'B priv':>7}"
          "  ms per step: " + " / ".join(PHASES), file=file)
    for r in results:
        phases = r["time_per_step_s"]
        one = baseline.get((r["case"], r["size"]))
        ratio = r["particle_steps_per_s"] / one if one else float("nan")
        print(f"{r['case']:<11}{r['size']:<7}{r['threads']:>4}{r['particles']:>10}{r['steps']:>6}"
              f"{r['particle_steps_per_s']:>11.3e}{r['slowest_particle_steps_per_s']:>10.2e}"
              f"{ratio:>9.2f}{r['pairs_per_particle']:>8.1f}{r['pair_steps_per_s']:>10.2e}"
              f"{r['floor_particle_steps_per_s']:>10.2e}"
              f"{r['fraction_of_floor']:>7.2f}{r['bytes_per_particle']:>7.0f}"
              f"{r['bytes_per_particle_above_baseline']:>8.0f}{r['private_bytes_per_particle']:>7.0f}  "
              + " / ".join(f"{phases[p] * 1e3:.2f}" for p in PHASES), file=file)


def summary(results: list[dict]) -> dict:
    """Per case, the figures at SUMMARY_SIZE on 2 threads (or the most threads measured)."""
    chosen = {}
    for r in results:
        if r["size"] != SUMMARY_SIZE:
            continue
        if r["case"] not in chosen or r["threads"] > chosen[r["case"]]["threads"]:
            chosen[r["case"]] = {"particles": r["particles"], "particle_steps_per_s": r["particle_steps_per_s"],
                                 "bytes_per_particle": r["bytes_per_particle"],
                                 "private_bytes_per_particle": r["private_bytes_per_particle"],
                                 "threads": r["threads"],
                                 "fraction_of_floor": r["fraction_of_floor"]}
    return chosen


def cost_flatness(results: list[dict], name: str, threads: int, per: str = "particle") -> float | None:
    """Largest over smallest time per particle-step (per="particle") or per
    pair-step (per="pair": the pairs the loop evaluates, whose number per
    particle the geometry sets) across the sizes of one case and thread
    count (1.0 is perfectly linear scaling)."""
    field = {"particle": "particle_steps_per_s", "pair": "pair_steps_per_s"}[per]
    rates = [r[field] for r in results if r["case"] == name and r["threads"] == threads]
    return max(rates) / min(rates) if len(rates) > 1 else None
