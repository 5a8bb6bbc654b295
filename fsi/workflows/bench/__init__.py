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
from fsi.config import DensityDiffusion, KernelName, SPHParameters, dam_break_sound_speed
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
    #: DualSPHysics's CaseDambreak: a 0.12 x 0.12 x 0.45 m building in the tank and the scheme its
    #: XML sets (fsi.workflows.bench.build_bench_case); None: a plain column in a box
    obstacle_case: bool = False
    summary_size: str = "medium"             # the size `fsi bench --json --summary` reports
    window_s: float | None = None            # the simulated time each measurement steps through; None: a count


#: the water column of DualSPHysics's CaseDambreak (examples/main/01_DamBreak), in m
OBSTACLE_COLUMN_M = (0.4, 0.67, 0.3)
#: its tank (open at the top) and its building's lower corner and size, in m
OBSTACLE_TANK_M = (1.6, 0.67, 0.4)
OBSTACLE_BUILDING_M = ((0.9, 0.24, 0.0), (0.12, 0.12, 0.45))
#: its speed of sound: coefsound 20 x sqrt(g H) of the column's height, as DualSPHysics sets c0 [m/s]
OBSTACLE_SOUND_SPEED_M_S = 20.0 * math.sqrt(9.81 * OBSTACLE_COLUMN_M[2])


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
    # DualSPHysics's own 3D example at its dp (128,310 fluid particles, as in DualSPHysics) and two coarser
    # ones; over the first 0.03 s, as it was measured beside DualSPHysics 5.4
    "dambreak_obstacle3d": DamBreakBench("dambreak_obstacle3d", 3, OBSTACLE_COLUMN_M, OBSTACLE_TANK_M,
                                         KernelName.CUBIC_SPLINE, math.sqrt(3.0),
                                         {"small": 0.017, "medium": 0.012, "large": 0.0085},
                                         obstacle_case=True, summary_size="large", window_s=0.03),
}

#: particle-steps per timed measurement: long enough to average out noise
PARTICLE_STEPS_PER_MEASUREMENT = 1.0e7


#: the wall treatments `fsi bench --wall` measures
WALLS = ("dbc", "mdbc")


def build_bench_case(bench: DamBreakBench, size: str = SUMMARY_SIZE, wall: str = "dbc") -> Case:
    """The case at one size, its walls DBC or mDBC (with the default zero wall velocity)."""
    if wall not in WALLS:
        raise ValueError(f"unknown wall treatment {wall!r}; choose from {', '.join(WALLS)}")
    if bench.obstacle_case:
        return build_obstacle_case(bench, size, wall)
    dp = bench.spacing_m[size]
    p = SPHParameters(dim=bench.dim, particle_spacing_m=dp,
                      sound_speed_m_s=dam_break_sound_speed(bench.column_m[2]),
                      kernel=bench.kernel, smoothing_ratio=bench.smoothing_ratio, wall_treatment=wall)
    tank = tuple(math.ceil(extent / dp - 1e-6) * dp for extent in bench.tank_m)
    builder = CaseBuilder(p)
    builder.add_fluid_block((0, 0, 0), bench.column_m)
    builder.add_tank((0, 0, 0), tank)
    return builder.build(f"{bench.name}-{size}")


def obstacle_parameters(dp: float) -> SPHParameters:
    """CaseDambreak's scheme as its XML sets it, where fsi's defaults differ:
    cubic spline, h = sqrt(3) dp (coefh 1), artificial viscosity 0.1 on every
    pair, Fourtakas density diffusion 0.1, Verlet, CFL 0.2, c0 from coefsound
    20; no XSPH and no Shepard filter (DualSPHysics 5 has neither)."""
    return SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=OBSTACLE_SOUND_SPEED_M_S,
                         kernel=KernelName.CUBIC_SPLINE, smoothing_ratio=math.sqrt(3.0),
                         artificial_viscosity_alpha=0.1, density_diffusion=DensityDiffusion.FOURTAKAS,
                         density_diffusion_delta=0.1, xsph_epsilon=0.0, shepard_every_steps=0, cfl_number=0.2)


def obstacle_builder(dp: float, wall: str = "dbc", tank_layers: int | None = None,
                     building: bool = True) -> CaseBuilder:
    """CaseDambreak on DualSPHysics's lattice: particles at whole multiples
    of dp, the walls' inner layer on the tank's faces x = 0, y = 0, z = 0
    and the fluid from one dp off them (47 x 78 x 35 = 128,310 fluid
    particles at dp 0.0085, DualSPHysics's count); the far walls and the
    building on the lattice points nearest their faces. tank_layers: the
    walls' depth (None: what DBC needs; 0: no tank); building False leaves
    it out (fsi.workflows.bench.wall_cost)."""
    builder = CaseBuilder(obstacle_parameters(dp).with_changes(wall_treatment=wall))
    half = 0.5 * dp

    def on_lattice(length_m: float) -> float:       # the last lattice point at or before length_m, + dp / 2
        return (math.floor(length_m / dp + 1e-6) + 0.5) * dp

    column = [on_lattice(extent) for extent in OBSTACLE_COLUMN_M]
    builder.add_fluid_block((half, half, half), column)
    if tank_layers != 0:
        tank = [on_lattice(extent) - dp for extent in OBSTACLE_TANK_M]    # its inner box ends one dp before the face
        tank[1] = column[1]                                                  # the column spans the tank's width
        builder.add_tank((half, half, half), tank, layers=tank_layers)
    if building:
        (x0, y0, _), (sx, sy, sz) = OBSTACLE_BUILDING_M
        lower = [math.ceil(x0 / dp - 1e-6) * dp - half, math.ceil(y0 / dp - 1e-6) * dp - half, half]
        builder.add_boundary_block(lower, (on_lattice(x0 + sx), on_lattice(y0 + sy), on_lattice(sz)),
                                   name="building")
    return builder


def build_obstacle_case(bench: DamBreakBench, size: str, wall: str = "dbc") -> Case:
    """dambreak_obstacle3d at one size (obstacle_builder)."""
    return obstacle_builder(bench.spacing_m[size], wall).build(f"{bench.name}-{size}")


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


def measure(name: str, size: str, threads: int, steps: int, device: str = "cpu", wall_treatment: str = "dbc") -> dict:
    """Run in the current process: compile on the small size, build, then
    time `steps` steps (0: through the case's window_s of simulated time)
    and the floor on the same particles. device "gpu": the steps on the GPU
    (fsi.sph.gpu), the state left there until the timing ends; no floor
    or pair count (NaN), which are the CPU's. wall_treatment: "dbc" or "mdbc"."""
    import numba
    previous_threads = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:        # a caller in the same process (a test) gets its thread count back
        return _measure(name, size, threads, steps, device, wall_treatment)
    finally:
        numba.set_num_threads(previous_threads)


def _measure(name: str, size: str, threads: int, steps: int, device: str, wall_treatment: str) -> dict:
    from fsi.system import Simulation
    from fsi.workflows.bench.floor import fluid_pairs, time_floor

    bench = BENCH_CASES[name]
    bench.spacing_m[size]            # an unknown size fails here, before the warm-up compiles anything
    if steps <= 0 and bench.window_s is None:
        raise ValueError(f"{name} has no window of simulated time: give a positive step count")
    on_gpu = device == "gpu"
    warm_up = Simulation(build_bench_case(bench, "small", wall_treatment), device=device)   # compiles or loads the cache
    for _ in range(max(warm_up.parameters.shepard_every_steps, 2) + 1):   # up to the first Shepard filter
        warm_up.step()
    if not on_gpu:
        time_floor(warm_up, 1)
    del warm_up
    baseline_rss = _peak_rss_bytes()
    case = build_bench_case(bench, size, wall_treatment)
    simulation = Simulation(case, device=device)
    simulation.host_state_every_steps = 0         # the GPU's state stays on the device while timed
    pairs_at_start = fluid_pairs(simulation) if not on_gpu else math.nan   # before the peak memory count
    build_peak_rss = _peak_rss_bytes()
    peak_was_reset = _reset_peak_rss()
    for _ in range(2):                       # the start-up (Euler) step and one Verlet step, not timed
        simulation.step()
    simulation.timings = type(simulation.timings)()
    simulated_from = simulation.time_s
    start = time.perf_counter()
    if steps > 0:
        for _ in range(steps):
            simulation.step()
    else:
        while simulation.time_s < bench.window_s:
            simulation.step()
            steps += 1
    if on_gpu:
        simulation.device_stepper.cuda.synchronize()    # the launches are asynchronous
    wall = time.perf_counter() - start
    simulation.synchronise()
    simulated = simulation.time_s - simulated_from
    peak_rss = _peak_rss_bytes()
    # No peak of the private part alone exists; the file-backed part does not
    # grow while stepping (no library is loaded), so this is its peak.
    file_backed = _file_backed_rss_bytes()
    peak_private = peak_rss - file_backed if file_backed is not None else math.nan
    particles = case.state.count
    pairs = 0.5 * (pairs_at_start + fluid_pairs(simulation)) if not on_gpu else math.nan   # the window's mean
    floor_s = time_floor(simulation, max(3, steps // 10)) if not on_gpu else math.nan
    phases = {phase: seconds / steps for phase, seconds in simulation.timings.as_dict().items()}
    phases["other"] = max(wall / steps - sum(phases.values()), 0.0)     # time step, guards, Python
    throughput = particles * steps / wall
    return {"case": name, "size": size, "threads": threads, "device": device, "wall_treatment": wall_treatment,
            "dp_m": bench.spacing_m[size],
            "particles": particles, "fluid_particles": case.fluid_count, "steps": steps, "wall_s": wall,
            "simulated_s": simulated, "wall_s_per_simulated_s": wall / simulated,
            "particle_steps_per_s": throughput, "fluid_particle_steps_per_s": case.fluid_count * steps / wall,
            "time_per_step_s": phases,
            "pairs_per_particle": pairs / particles, "pair_steps_per_s": pairs * steps / wall,
            "floor_particle_steps_per_s": particles / floor_s, "fraction_of_floor": throughput * floor_s / particles,
            "peak_rss_bytes": peak_rss, "bytes_per_particle": peak_rss / particles,
            "bytes_per_particle_above_baseline": (peak_rss - baseline_rss) / particles,
            "private_bytes_per_particle": peak_private / particles, "file_backed_rss_bytes": file_backed,
            "baseline_rss_bytes": baseline_rss, "build_peak_rss_bytes": build_peak_rss,
            "peak_is_stepping_only": peak_was_reset}


def default_steps(name: str, size: str) -> int:
    """The steps of one measurement: 0 (through the window) for a case with a
    window of simulated time, else about PARTICLE_STEPS_PER_MEASUREMENT."""
    if BENCH_CASES[name].window_s is not None:
        return 0
    particles = build_bench_case(BENCH_CASES[name], size).state.count
    return int(min(2000, max(10, PARTICLE_STEPS_PER_MEASUREMENT / particles)))


def sizes_of(name: str, sizes: tuple[str, ...] | None = None, summary_only: bool = False) -> tuple[str, ...]:
    """The sizes measured of a case: its summary size alone, the given ones, or all it has."""
    bench = BENCH_CASES[name]
    if summary_only:
        return (bench.summary_size,)
    return tuple(sizes) if sizes is not None else tuple(bench.spacing_m)


def run_benchmarks(cases=("dambreak2d", "dambreak3d", "dambreak_obstacle3d"), sizes=None, threads=(1, 2),
                   progress=None, repeats: int = 1, summary_only: bool = False, device: str = "cpu",
                   walls: tuple[str, ...] = ("dbc",)) -> list[dict]:
    """One subprocess per (case, size, threads) and repeat, after one per
    case that only fills the compile cache; `progress(result)` after each.
    sizes: those of every case (None: all each case has; summary_only: each
    case's summary size). With repeats > 1 the measurements run in
    interleaved rounds (every case, size and thread count once per round),
    so that a slow spell of a shared machine falls on all sizes alike rather
    than on one, and each row keeps its fastest repeat (see best_of_repeats).
    device "gpu": every measurement on the GPU, at one thread count (the
    first: the CPU threads only launch kernels there). walls: each
    measurement with each wall treatment, one after the other (mDBC's cost
    against DBC's, as a ratio within one round)."""
    if device == "gpu":
        threads = threads[:1]
    for name in cases:
        # compile into Numba's cache first, in a process of its own: a measuring process that
        # compiled would keep LLVM's memory (about 40 B per particle at 1e6 particles)
        for wall in walls:
            _measure_in_subprocess(name, "small", threads[0], 1, device, wall)
    measurements = []
    for _ in range(repeats):
        for name in cases:
            for size in sizes_of(name, sizes, summary_only):
                steps = default_steps(name, size)
                for count in threads:
                    for wall in walls:
                        measurements.append(_measure_in_subprocess(name, size, count, steps, device, wall))
                        if progress is not None:
                            progress(measurements[-1])
    return best_of_repeats(measurements)


def _measure_in_subprocess(name: str, size: str, threads: int, steps: int, device: str = "cpu",
                           wall: str = "dbc") -> dict:
    """measure() in a process of its own (`python -m fsi.workflows.bench`); a failed
    one is reported with the end of what it wrote to stderr."""
    process = subprocess.run([sys.executable, "-m", "fsi.workflows.bench", name, size, str(threads), str(steps),
                              device, wall], capture_output=True, text=True)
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
        key = (m["case"], m["size"], m["threads"], m.get("device", "cpu"), m.get("wall_treatment", "dbc"))
        rows.setdefault(key, []).append(m)
    best = []
    for repeats in rows.values():
        row = dict(max(repeats, key=lambda m: m["particle_steps_per_s"]))
        row["repeats"] = len(repeats)
        row["slowest_particle_steps_per_s"] = min(m["particle_steps_per_s"] for m in repeats)
        row["slowest_fluid_particle_steps_per_s"] = min(m["fluid_particle_steps_per_s"] for m in repeats)
        for field in ("peak_rss_bytes", "bytes_per_particle", "bytes_per_particle_above_baseline",
                      "private_bytes_per_particle"):
            row[field] = max(m[field] for m in repeats)
        best.append(row)
    return best


PHASES = ("neighbours", "fluid_forces", "integration", "coupling", "output", "open_boundaries", "other")


def print_table(results: list[dict], file=None) -> None:
    file = file or sys.stdout
    baseline = {(r["case"], r["size"], r.get("wall_treatment", "dbc")): r["particle_steps_per_s"] for r in results
                if r["threads"] == 1}
    print(f"{'case':<25}{'size':<7}{'thr':>4}{'particles':>10}{'fluid':>9}{'steps':>6}{'p-steps/s':>11}"
          f"{'fluid p-s/s':>12}{'slowest':>10}{'vs 1 thr':>9}{'wall/sim':>9}"
          f"{'pairs/p':>8}{'pair-st/s':>10}{'floor':>10}{'/floor':>7}{'B/part':>7}{'B/part+':>8}{'B priv':>7}"
          "  ms per step: " + " / ".join(PHASES), file=file)
    for r in results:
        phases = r["time_per_step_s"]
        treatment = r.get("wall_treatment", "dbc")
        one = baseline.get((r["case"], r["size"], treatment))
        ratio = r["particle_steps_per_s"] / one if one else float("nan")
        label = r["case"] if treatment == "dbc" else f"{r['case']} {treatment}"
        print(f"{label:<25}{r['size']:<7}{r['threads']:>4}{r['particles']:>10}{r['fluid_particles']:>9}"
              f"{r['steps']:>6}{r['particle_steps_per_s']:>11.3e}{r['fluid_particle_steps_per_s']:>12.3e}"
              f"{r['slowest_fluid_particle_steps_per_s']:>10.2e}{ratio:>9.2f}{r['wall_s_per_simulated_s']:>9.0f}"
              f"{r['pairs_per_particle']:>8.1f}{r['pair_steps_per_s']:>10.2e}"
              f"{r['floor_particle_steps_per_s']:>10.2e}"
              f"{r['fraction_of_floor']:>7.2f}{r['bytes_per_particle']:>7.0f}"
              f"{r['bytes_per_particle_above_baseline']:>8.0f}{r['private_bytes_per_particle']:>7.0f}  "
              + " / ".join(f"{phases[p] * 1e3:.2f}" for p in PHASES), file=file)


def wall_cost_ratios(results: list[dict]) -> list[dict]:
    """mDBC's time per step over DBC's, per case, size and thread count
    measured with both (at equal particles: the same case)."""
    by_key = {(r["case"], r["size"], r["threads"], r.get("wall_treatment", "dbc")): r for r in results}
    ratios = []
    for (case, size, threads, treatment), row in by_key.items():
        other = by_key.get((case, size, threads, "dbc"))
        if treatment == "mdbc" and other is not None:
            ratios.append({"case": case, "size": size, "threads": threads,
                           "mdbc_over_dbc": other["particle_steps_per_s"] / row["particle_steps_per_s"]})
    return ratios


def summary(results: list[dict]) -> dict:
    """Per case, the figures at its summary size on 2 threads (or the most
    threads measured), of its DBC walls; with mDBC measured too, the cost
    ratio mdbc_over_dbc beside them."""
    chosen = {}
    ratios = {(r["case"], r["size"], r["threads"]): r["mdbc_over_dbc"] for r in wall_cost_ratios(results)}
    for r in results:
        if r["size"] != BENCH_CASES[r["case"]].summary_size or r.get("wall_treatment", "dbc") != "dbc":
            continue
        if r["case"] not in chosen or r["threads"] > chosen[r["case"]]["threads"]:
            chosen[r["case"]] = {"size": r["size"], "particles": r["particles"],
                                 "fluid_particles": r["fluid_particles"],
                                 "particle_steps_per_s": r["particle_steps_per_s"],
                                 "fluid_particle_steps_per_s": r["fluid_particle_steps_per_s"],
                                 "wall_s_per_simulated_s": r["wall_s_per_simulated_s"],
                                 "bytes_per_particle": r["bytes_per_particle"],
                                 "private_bytes_per_particle": r["private_bytes_per_particle"],
                                 "threads": r["threads"],
                                 "fraction_of_floor": r["fraction_of_floor"]}
            ratio = ratios.get((r["case"], r["size"], r["threads"]))
            if ratio is not None:
                chosen[r["case"]]["mdbc_over_dbc"] = ratio
    return chosen


def cost_flatness(results: list[dict], name: str, threads: int, per: str = "particle") -> float | None:
    """Largest over smallest time per particle-step (per="particle"), per
    fluid particle-step (per="fluid") or per pair-step (per="pair": the
    pairs the loop evaluates, whose number per particle the geometry sets)
    across the sizes of one case and thread count (1.0 is perfectly linear
    scaling)."""
    field = {"particle": "particle_steps_per_s", "fluid": "fluid_particle_steps_per_s",
             "pair": "pair_steps_per_s"}[per]
    rates = [r[field] for r in results if r["case"] == name and r["threads"] == threads
             and r.get("wall_treatment", "dbc") == "dbc"]
    return max(rates) / min(rates) if len(rates) > 1 else None
