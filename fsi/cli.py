"""Command line: fsi list | run | plot | validate | bench | ensemble | study | advise."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fsi.config import ConfigError, DensityDiffusion, IntegratorName, KernelName, MdbcSlip, WallTreatment


def _scheme_options(args) -> dict:
    options = {}
    for name in ("kernel", "integrator", "density_diffusion", "wall_treatment", "mdbc_slip",
                 "artificial_viscosity_alpha", "shifting_coefficient"):
        value = getattr(args, name, None)
        if value is not None:
            options[name] = value
    if getattr(args, "shepard_every", None) is not None:
        options["shepard_every_steps"] = args.shepard_every
    if getattr(args, "wall_layers", None) is not None:
        options["wall_layer_count"] = args.wall_layers
    return options


def _names(choices) -> list[str]:
    """The command-line names of a config enum's members."""
    return [member.value for member in choices]


def _add_scheme_arguments(parser):
    parser.add_argument("--dp", type=float, help="particle spacing [m] (default: the case's)")
    parser.add_argument("--t-end", type=float, dest="t_end", help="simulated end time [s] (default: the case's)")
    parser.add_argument("--kernel", choices=_names(KernelName))
    parser.add_argument("--integrator", choices=_names(IntegratorName))
    parser.add_argument("--density-diffusion", dest="density_diffusion", choices=_names(DensityDiffusion))
    parser.add_argument("--wall", dest="wall_treatment", choices=_names(WallTreatment), help="wall treatment")
    parser.add_argument("--mdbc-slip", dest="mdbc_slip", choices=_names(MdbcSlip),
                        help="velocity of fixed mDBC walls: zero, or the fluid's mirrored across the wall")
    parser.add_argument("--wall-layers", dest="wall_layers", type=int, metavar="N",
                        help="layers of particles in tanks' walls and structures (default: a kernel support, what "
                             "DBC needs; mDBC walls hold with one fewer)")
    parser.add_argument("--alpha", dest="artificial_viscosity_alpha", type=float,
                        help="Monaghan artificial viscosity alpha (seed Eq. 6; default: the case's)")
    parser.add_argument("--shifting", dest="shifting_coefficient", type=float, metavar="A",
                        help="particle shifting coefficient A (Lind et al. 2012; about 2; 0 = off, the default)")
    parser.add_argument("--shepard-every", dest="shepard_every", type=int, help="Shepard filter period in steps (0 = off)")
    parser.add_argument("--adapter", help="rigid-body backend for cases with bodies: builtin (default) or pybullet")


def cmd_list(args) -> int:
    from fsi.run.registry import scenario_entries
    from fsi.validation import case_factories, get_case
    scenarios, cases = scenario_entries(), case_factories()
    width = max(len(name) for name in [*cases, *scenarios]) + 2
    for name, entry in scenarios.items():
        dims = "/".join(str(d) for d in entry.dims)
        print(f"{name:<{width}}scenario    {dims}D  {entry.description}")
    for name in cases:
        case = get_case(name)
        reported = (f"  [reported: the data's set-up is incomplete: {case.reported_only}]"
                    if case.reported_only else "")
        print(f"{name:<{width}}validation  {case.dim}D  {case.description}{reported}")
    return 0


def _cases_with_parts() -> list[str]:
    from fsi.validation import case_factories, get_case
    return [name for name in case_factories() if get_case(name).parts]


def _check_adapter(args) -> None:
    """An unknown or uninstalled backend is refused before any compute."""
    if args.adapter is not None:
        from fsi.bodies.backends import check_backend
        check_backend(args.adapter)


def cmd_validate(args) -> int:
    from fsi.validation import get_case
    case = get_case(args.name, dim=args.dim, **_scheme_options(args))
    if args.dp is not None and args.dp <= 0:
        raise ConfigError(f"--dp must be positive, got {args.dp}")
    _check_adapter(args)
    options = {}
    if args.parts:
        if not case.parts:
            raise ConfigError(f"{args.name} is not made of named runs; --part is for "
                              f"{', '.join(n for n in _cases_with_parts())}")
        unknown = [part for part in args.parts if part not in case.parts]
        if unknown:
            raise ConfigError(f"{args.name} has no part {unknown[0]!r}; its parts: {', '.join(case.parts)}")
        options["parts"] = tuple(args.parts)
    result = case.run(dp=args.dp, end_time_s=args.t_end, progress=not args.json and sys.stderr.isatty(),
                      plot_path=args.plot, adapter=args.adapter, **options)
    if args.json:
        print(result.to_json())
    else:
        print(f"{result.name}: dp = {result.dp:g} m, {result.particles} particles, {result.steps} steps, "
              f"t = {result.sim_time_s:.4g} s, wall {result.wall_s:.1f} s, {result.status}")
        for key, value in result.metrics.items():
            print(f"  {key:<16} {value}   reference: {result.reference.get(key, '')}")
        print("  passed" if result.passed else "  NOT passed")
        if case.reported_only:
            print(f"  reported: the data's set-up is incomplete: {case.reported_only}")
    return 0 if result.passed or not args.strict else 1


def _checkpoint_policy(args):
    from fsi.run.checkpoint import CheckpointPolicy
    if args.checkpoint_every_steps is None and args.checkpoint_every_s is None:
        return CheckpointPolicy()
    return CheckpointPolicy(every_steps=args.checkpoint_every_steps, every_wall_s=args.checkpoint_every_s)


def _restart(args):
    """The checkpoint of --restart DIR, after checking the command line agrees with it."""
    from fsi.run import checkpoint
    given = [flag for flag, value in (("--dp", args.dp), ("--dim", args.dim), ("--out", args.out),
                                      ("--output-interval", args.output_interval), ("--adapter", args.adapter))
             if value is not None] + (["scheme options"] if _scheme_options(args) else [])
    if given:
        raise ConfigError(f"--restart continues a run with its own settings; drop {', '.join(given)} "
                          "(only --t-end may extend it)")
    return checkpoint.load(args.restart)


def _runnable(name: str):
    """('scenario', ScenarioEntry) or ('validation', ValidationCase) for a
    registered name, a scene file or MODULE:ATTRIBUTE."""
    from fsi.run.registry import get_scenario, is_scene_source, scenario_names
    from fsi.validation import case_factories, get_case
    if is_scene_source(name) or name in scenario_names():
        return "scenario", get_scenario(name)
    if name in case_factories():
        return "validation", get_case(name)
    raise ConfigError(f"unknown scenario or validation case {name!r}; fsi list shows them all, "
                      "and a scene of your own runs as fsi run path/to/scene.py or MODULE:ATTRIBUTE")


def _validation_recipe(scheme: dict, dp: float, end_time_s: float) -> dict:
    """What a restart rebuilds a validation case's scene from (kept in its checkpoint)."""
    return {"kind": "validation", "scheme": scheme, "dp": dp, "end_time_s": end_time_s}


def cmd_run(args) -> int:
    """One path for every runnable thing: find it, build its scene (from
    the command line, or from a checkpoint's recipe), run it, summarise."""
    from fsi.run.runner import print_summary, run_scene, scenario_recipe, writable_directory
    from fsi.run.scene import config_from_json, configure
    from fsi.validation import get_case
    if args.name is None and args.restart is None:
        raise ConfigError("name a scenario, a validation case or a scene file (fsi list), or give --restart DIR")
    if args.device == "gpu":
        from fsi.sph.gpu import require_cuda
        require_cuda()                          # no GPU: said before anything is built or made
        if args.restart is not None:
            raise ConfigError("a run on the GPU does not continue from a checkpoint yet: restart it with "
                              "--device cpu")
    found = _runnable(args.name) if args.name is not None else None
    if found is not None and found[0] == "validation" and found[1].not_one_run:
        raise ConfigError(found[1].not_one_run)       # before any checkpoint is read or directory made
    restart = _restart(args) if args.restart is not None else None
    if restart is not None:
        run = restart.run
        if found is None:
            found = _runnable(run.get("source", run["name"]) if run["kind"] == "scenario" else run["name"])
        if found[1].name != run["name"]:
            raise ConfigError(f"{args.restart} is a run of {run['name']!r}, not {found[1].name!r}")
        kind, adapter, out = run["kind"], run["adapter"], Path(args.restart)
        if kind == "scenario":
            entry = found[1]
            config = configure(entry, end_time_s=args.t_end, base=config_from_json(entry.config_type, run["config"]))
            scene = entry.build(config)
            scene.output_interval_s = run["output_interval_s"]
            recipe = scenario_recipe(scene, entry.source)
        else:
            case = get_case(run["name"], **run["scheme"])
            end = args.t_end or run["end_time_s"]
            scene = case.scene(run["dp"], end, run["output_interval_s"])
            recipe = _validation_recipe(run["scheme"], run["dp"], end)
        print(f"{scene.name}: continuing {out} from t = {restart.time_s:.4g} s (step {restart.scalars['step_count']})",
              file=sys.stderr)
    else:
        kind, adapter = found[0], args.adapter
        if kind == "scenario":
            entry = found[1]
            if _scheme_options(args):
                raise ConfigError("scheme options (--kernel, --integrator, ...) apply to validation cases; "
                                  "a scenario's scheme is in its config")
            config = configure(entry, dp=args.dp, end_time_s=args.t_end, dim=args.dim)
            _check_adapter(args)
            scene = entry.build(config)
            if args.output_interval is not None:
                scene.output_interval_s = args.output_interval
            recipe = scenario_recipe(scene, entry.source)
        else:
            if args.dim is not None:
                raise ConfigError("--dim applies to scenarios; a validation case that offers 2D runs it with "
                                  "fsi validate CASE --dim 2")
            scheme = _scheme_options(args)
            _check_adapter(args)
            case = get_case(args.name, **scheme)
            if args.dp is not None and not args.dp > 0:
                raise ConfigError(f"--dp must be positive, got {args.dp}")
            dp = args.dp if args.dp is not None else case.default_dp()
            end = args.t_end or case.end_time_s()
            scene = case.scene(dp, end, args.output_interval or end / 50)
            recipe = _validation_recipe(scheme, dp, end)
        out = writable_directory(args.out or Path("runs") / scene.name)
    result = run_scene(scene, out, adapter=adapter, progress=sys.stderr.isatty(), checkpoints=_checkpoint_policy(args),
                       restart=restart, recipe=recipe, device=args.device)
    print_summary(result)
    return 0 if result.status == "completed" else 2


def cmd_plot(args) -> int:
    from fsi.run.plots import plot_run
    for path in plot_run(Path(args.run_dir)):
        print(path)
    return 0


def cmd_bench(args) -> int:
    if args.open_boundaries:
        from fsi.workflows.bench.open_boundaries import SPACINGS_M, open_boundary_cost, print_open_boundary_cost
        results = []
        for dp in SPACINGS_M:
            results.append(open_boundary_cost(dp))
            if not args.json:
                print_open_boundary_cost(results[-1])
        if args.json:
            from fsi.run.io import json_text
            print(json_text(results))
        return 0
    from fsi.workflows.bench import (BENCH_CASES, WALLS, cost_flatness, print_table, run_benchmarks, sizes_of, summary,
                                     wall_cost_ratios)
    threads = tuple(int(t) for t in args.threads.split(","))
    cases = tuple(args.cases.split(","))
    sizes = tuple(args.sizes.split(",")) if args.sizes is not None else None
    summary_only = args.summary and sizes is None
    for name in cases:
        if name not in BENCH_CASES:
            raise ConfigError(f"unknown benchmark case {name!r}; choose from {', '.join(BENCH_CASES)}")
        for size in sizes_of(name, sizes, summary_only):
            if size not in BENCH_CASES[name].spacing_m:
                raise ConfigError(f"unknown size {size!r} for {name}; choose from {', '.join(BENCH_CASES[name].spacing_m)}")
    if any(t < 1 for t in threads):
        raise ConfigError("--threads takes positive thread counts")
    if args.repeats < 1:
        raise ConfigError("--repeats takes a positive count")
    walls = tuple(args.wall.split(","))
    for wall in walls:
        if wall not in WALLS:
            raise ConfigError(f"unknown wall treatment {wall!r} for --wall; choose from {', '.join(WALLS)}")
    if args.device == "gpu":
        from fsi.sph.gpu import require_cuda
        require_cuda()                     # no GPU: said here, not in each measuring process
        if "mdbc" in walls:
            raise ConfigError("the GPU path runs DBC walls only: --wall dbc with --device gpu")
    progress = None if args.json else (lambda r: print(f"  measured {r['case']} {r['size']} on {r['threads']} thread(s)",
                                                       file=sys.stderr, flush=True))
    try:
        results = run_benchmarks(cases, sizes, threads, progress, repeats=args.repeats, summary_only=summary_only,
                                 device=args.device, walls=walls)
    except RuntimeError as error:          # a measuring process failed: its own error, not this traceback
        print(f"fsi bench: error: {error}", file=sys.stderr)
        return 1
    if args.json:
        from fsi.run.io import json_text
        print(json_text(summary(results) if args.summary else results))
        return 0
    print_table(results)
    for name in cases:
        for count in threads:
            spread = cost_flatness(results, name, count)
            if spread is not None:
                print(f"{name}, {count} thread(s): fastest / slowest over the sizes: particle-steps/s {spread:.2f}, "
                      f"fluid particle-steps/s {cost_flatness(results, name, count, per='fluid'):.2f}, "
                      f"pair-steps/s {cost_flatness(results, name, count, per='pair'):.2f}")
    for ratio in wall_cost_ratios(results):
        print(f"{ratio['case']} {ratio['size']}, {ratio['threads']} thread(s): mDBC / DBC time per step "
              f"= {ratio['mdbc_over_dbc']:.2f}")
    return 0


def cmd_ensemble(args) -> int:
    from fsi.workflows import ensemble
    parameters = {}
    for text in args.param or []:
        name, values = ensemble.parse_parameter(text)
        if name in parameters:
            raise ConfigError(f"--param {name} is given twice")
        parameters[name] = values
    shared = {}
    if args.dp is not None:
        shared["dp"] = args.dp
    if args.t_end is not None:
        shared["end_time_s"] = args.t_end
    if args.resume is not None:
        if args.out is not None and Path(args.out) != Path(args.resume):
            raise ConfigError("give either --out DIR (a new ensemble) or --resume DIR (an existing one)")
        if shared or args.samples is not None or args.adapter is not None:
            raise ConfigError("--resume takes every setting from the ensemble's ensemble.json; give only "
                              "--resume DIR (and --scheduler/--workers)")
        out = Path(args.resume)
    elif args.out is None:
        raise ConfigError("--out DIR is required: where the members' run directories and the table go")
    else:
        out = Path(args.out)
        _check_adapter(args)
    table = ensemble.run(args.scenario, parameters, out, samples=args.samples, seed=args.seed, shared=shared,
                         adapter=args.adapter, scheduler=args.scheduler, workers=args.workers,
                         resume=args.resume is not None, progress=sys.stderr.isatty())
    failed = [row for row in table if row["status"] == "failed"]
    statuses = {}
    for row in table:
        statuses[row["status"].split(":")[0]] = statuses.get(row["status"].split(":")[0], 0) + 1
    print(f"{len(table)} members: " + ", ".join(f"{n} {s}" for s, n in statuses.items()))
    for row in failed:
        print(f"  {row['member']} failed after {row['attempts']} attempt(s): {row['error']}")
    print(f"table: {out / ensemble.TABLE}")
    return 0 if not failed else 3


def _spacings(text):
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--dp takes numbers separated by commas, got {text!r}") from None


def cmd_advise(args) -> int:
    from fsi.workflows.advise import advise, describe, parse_target
    from fsi.validation import case_factories, get_case
    if args.case not in case_factories():
        raise ConfigError(f"unknown validation case {args.case!r}; known: {', '.join(sorted(case_factories()))}")
    if not get_case(args.case).has_error_metrics:
        raise ConfigError(f"{args.case} compares runs with each other, not with data: it has no error metric "
                          "to advise on (fsi validate reports its differences)")
    metric, target = parse_target(args.target)

    def show(run):
        print(f"  ran dp = {run.dp:.4g} m: {metric} = {run.error:.4g} in {run.wall_s:.1f} s", file=sys.stderr,
              flush=True)
    advice = advise(args.case, metric, target, variant=args.variant, study_csv=args.study,
                    dps=_spacings(args.dp) if args.dp else None, verify=args.verify,
                    progress=None if args.json else show)
    from fsi.run.io import json_text
    print(json_text(advice.as_dict()) if args.json else describe(advice))
    return 0


def cmd_study(args) -> int:
    from fsi.workflows.study import plan, run_study

    points = plan(args.case, _spacings(args.dp) if args.dp else None,
                  [v.strip() for v in args.variants.split(",")] if args.variants else None)
    out = Path(args.out or Path("runs") / f"study_{args.case}")

    def show(row):
        figures = ", ".join(f"{k} {v:.4g}" for k, v in row.items() if k.endswith("_error")
                            and isinstance(v, float))
        print(f"{row['variant']:<11} dp {row['dp']:<9.4g} {row.get('particles', '-'):>7} particles "
              f"{row.get('wall_s', float('nan')):8.1f} s  {row['status']}  {figures}", flush=True)
    run_study(args.case, points, out, progress=show)
    print(f"table: {out / 'study.csv'}; charts: {out}/study_*.png")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="fsi", description="SPH fluid-structure interaction")
    commands = parser.add_subparsers(dest="command", required=True)

    commands.add_parser("list", help="list the cases").set_defaults(handler=cmd_list)

    validate = commands.add_parser("validate", help="run a validation case and compare with experiment")
    validate.add_argument("name")
    _add_scheme_arguments(validate)
    validate.add_argument("--dim", type=int, choices=[2, 3], help="run a 3D extrusion case (dambreak3d) as its "
                          "2D section")
    validate.add_argument("--json", action="store_true", help="print one JSON object")
    validate.add_argument("--plot", type=Path, help="write a PNG of simulation against experiment")
    validate.add_argument("--strict", action="store_true", help="exit 1 when the case does not pass")
    validate.add_argument("--part", action="append", dest="parts", metavar="PART",
                          help="of a case made of several runs, run only this one (repeatable): "
                               "floating_section_waves T1.158|T0.897|T0.634, floating_section_decay heave|roll")
    validate.set_defaults(handler=cmd_validate)

    run = commands.add_parser("run", help="run a scenario, a validation case or a scene file of your own, and "
                              "write HDF5 + XDMF output")
    run.add_argument("name", nargs="?", help="a name of fsi list, path/to/scene.py (a file with a SCENARIO), or "
                     "MODULE:ATTRIBUTE (not needed with --restart)")
    run.add_argument("--out", help="output directory (default: runs/NAME)")
    run.add_argument("--dim", type=int, choices=[2, 3], help="2D or 3D, where a scenario offers both")
    run.add_argument("--output-interval", type=float, dest="output_interval", help="frame interval [s]")
    run.add_argument("--restart", metavar="RUN_DIR", help="continue the run in RUN_DIR from its last checkpoint")
    run.add_argument("--checkpoint-every-steps", type=int, dest="checkpoint_every_steps",
                     help="write RUN_DIR/checkpoint.h5 every N steps")
    run.add_argument("--checkpoint-every-s", type=float, dest="checkpoint_every_s",
                     help="... every S seconds of wall-clock time (default 60 when neither is given)")
    run.add_argument("--device", choices=["cpu", "gpu"], default="cpu",
                     help="gpu: the particles stepped on a CUDA GPU with numba-cuda (fluid and fixed DBC walls, "
                          "Verlet; no checkpoints yet)")
    _add_scheme_arguments(run)
    run.set_defaults(handler=cmd_run)

    plot = commands.add_parser("plot", help="PNGs of a run directory: particle frames, bodies, instruments")
    plot.add_argument("run_dir")
    plot.set_defaults(handler=cmd_plot)

    bench = commands.add_parser("bench", help="throughput in particle-steps and fluid particle-steps per second")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--summary", action="store_true", help="with --json: one object of the 2-thread figures")
    bench.add_argument("--threads", default="1,2")
    bench.add_argument("--cases", default="dambreak2d,dambreak3d,dambreak_obstacle3d")
    bench.add_argument("--sizes", default=None,
                       help="comma list of small, medium, large (default all three; with --summary, each case's summary "
                            "size: medium, large for dambreak_obstacle3d at DualSPHysics's dp)")
    bench.add_argument("--repeats", type=int, default=1,
                       help="measure everything R times in interleaved rounds and keep each row's fastest "
                            "(on a shared machine single runs of one measurement spread by 10-50 %%)")
    bench.add_argument("--device", choices=["cpu", "gpu"], default="cpu",
                       help="gpu: the measurements on a CUDA GPU (numba-cuda), the thread counts then ignored")
    bench.add_argument("--wall", default="dbc",
                       help="dbc, mdbc, or dbc,mdbc: each measurement with each, and mDBC's time per step over "
                            "DBC's printed (and in --summary as mdbc_over_dbc)")
    bench.add_argument("--open-boundaries", action="store_true",
                       help="instead: the cost of inlets and outlets, open_channel2d with and without them")
    bench.set_defaults(handler=cmd_bench)

    members = commands.add_parser("ensemble", help="many runs of a scenario over its config, on Dask")
    members.add_argument("scenario", nargs="?", help="the scenario: a name of fsi list, path/to/scene.py or "
                         "MODULE:ATTRIBUTE (not needed with --resume)")
    members.add_argument("--param", action="append", metavar="NAME=VALUES",
                         help="a config field and its values V1,V2,... (a grid), or LOW:HIGH with --samples")
    members.add_argument("--samples", type=int, help="a Latin-hypercube sample of N members over the ranges")
    members.add_argument("--seed", type=int, default=0, help="the Latin hypercube's seed (default 0)")
    members.add_argument("--scheduler", help="a running Dask scheduler, tcp://HOST:PORT (default: a local cluster)")
    members.add_argument("--workers", type=int, help="local cluster worker processes (default: one per core)")
    members.add_argument("--out", help="the ensemble's directory")
    members.add_argument("--resume", metavar="DIR", help="run the members of DIR that have no valid summary")
    members.add_argument("--dp", type=float, help="particle spacing [m] for every member")
    members.add_argument("--t-end", type=float, dest="t_end", help="simulated end time [s] for every member")
    members.add_argument("--adapter", help="rigid-body backend: builtin (default) or pybullet")
    members.set_defaults(handler=cmd_ensemble)

    study = commands.add_parser("study", help="a validation case over resolutions and scheme variants: "
                                "error against wall time")
    study.add_argument("case")
    study.add_argument("--dp", help="particle spacings, comma separated (default: the case's x 2, 1.5, 1)")
    study.add_argument("--variants", help="comma separated, from: baseline, wendland, cubic, no_shepard, "
                       "diffusion, symplectic, mdbc (default: baseline at every dp, three more at the coarsest)")
    study.add_argument("--out", help="output directory (default runs/study_CASE)")
    study.set_defaults(handler=cmd_study)

    advise = commands.add_parser("advise", help="the coarsest dp at which a validation case meets an error "
                                 "target, and the expected wall time")
    advise.add_argument("case")
    advise.add_argument("--target", required=True, help="METRIC=VALUE, an error metric of the case, e.g. "
                        "pressure_error=0.005")
    advise.add_argument("--study", help="a study.csv from fsi study to take the runs from (default: run the "
                        "case coarse to fine)")
    advise.add_argument("--variant", default="baseline", help="the scheme variant (as fsi study names them)")
    advise.add_argument("--dp", help="spacings to run, comma separated (default: the case's dp x 2, 1.5, 4/3, 1)")
    advise.add_argument("--verify", action="store_true", help="run the case at an extrapolated dp and report it")
    advise.add_argument("--json", action="store_true")
    advise.set_defaults(handler=cmd_advise)

    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except (ConfigError, KeyError, ValueError) as error:
        message = error.args[0] if error.args else str(error)
        print(f"fsi {args.command}: error: {message}", file=sys.stderr)
        return 2
    except OSError as error:            # a file that cannot be read or written: the system's own words
        print(f"fsi {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
