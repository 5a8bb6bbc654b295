"""Do two trees of fsi compute the same figures? For a change that moves code
and must change nothing it computes.

    python tests/same_figures.py record TREE OUT     # every case and scenario, run with TREE's fsi
    python tests/same_figures.py compare OUT_A OUT_B # equal to the last digit, or each difference
    python tests/same_figures.py speed TREE_A TREE_B [ROUNDS]   # throughput of B over A, in one run

`record` runs, each in a fresh process that imports TREE's fsi (PYTHONPATH),
every name that `fsi list` prints:
- every validation case: `fsi validate NAME --json` at twice its default dp
  (coarse), to min(its end time, VALIDATE_END_S);
- every name: `fsi run NAME --t-end RUN_END_S --out DIR`, and the SHA-1 of
  every dataset of the HDF5 file it writes (particles at every frame, bodies,
  instrument series), so that the runs must agree to the bit, not only in
  their headline figures.
`speed` measures the bench's 2D and 3D dam breaks (medium size, 2 threads)
with each tree's own measuring process, the two trees alternated in ROUNDS
rounds (default 3) so that a slow spell of a shared machine falls on both,
and prints each tree's fastest round and the ratio B / A.

Wall times and phase timings are left out; every other field is compared as
written (floats by their repr). The JSON of the two trees may name a field
differently (FIELD_ALIASES): the comparison is of values. A field or dataset
that only the second tree writes is listed apart: new output is not a change.
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

VALIDATE_END_S = 0.2
RUN_END_S = 0.004
#: what differs from run to run, not from code to code
VOLATILE = {"wall_s", "timings_s", "phase_shares", "run_dir", "output"}
#: the same field under another name in another tree's JSON
FIELD_ALIASES = {"case": "name", "scenario": "name", "sim_time": "sim_time_s"}


def fsi(tree: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    environment = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([sys.executable, "-m", "fsi.cli", *args], cwd=cwd, env=environment,
                          capture_output=True, text=True, timeout=1800)


def normalised(value):
    """The JSON with volatile fields dropped, aliases resolved and nested
    'notes' merged into the top level."""
    if isinstance(value, dict):
        flat = dict(value)
        flat.update(flat.pop("notes", None) or {})
        return {FIELD_ALIASES.get(k, k): normalised(v) for k, v in sorted(flat.items()) if k not in VOLATILE}
    if isinstance(value, list):
        return [normalised(v) for v in value]
    return value


def dataset_digests(path: Path) -> dict[str, str]:
    import h5py
    digests = {}
    with h5py.File(path, "r") as run:
        def visit(name, item):
            if isinstance(item, h5py.Dataset) and not any(v in name for v in VOLATILE):
                digests[name] = hashlib.sha1(item[()].tobytes() if item.shape != () else
                                             repr(item[()]).encode()).hexdigest()
        run.visititems(visit)
    return digests


def record(tree: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    work = out / "runs"
    work.mkdir(exist_ok=True)
    listing = fsi(tree, "list", cwd=work)
    if listing.returncode:
        sys.exit(listing.stderr)
    figures = {}
    for line in listing.stdout.splitlines():
        name, kind = line.split()[:2]
        entry = {}
        if kind == "validation":
            probe = fsi(tree, "validate", name, "--json", "--t-end", "1e-5", cwd=work)
            if probe.returncode == 0:
                default = json.loads(probe.stdout.splitlines()[-1])
                end = min(VALIDATE_END_S, default.get("end_time_s") or VALIDATE_END_S)
                validated = fsi(tree, "validate", name, "--json", "--dp", repr(2 * default["dp"]),
                                "--t-end", repr(end), cwd=work)
                entry["validate"] = (normalised(json.loads(validated.stdout.splitlines()[-1]))
                                     if validated.returncode == 0 else {"error": validated.stderr[-500:]})
            else:
                entry["validate"] = {"error": probe.stderr[-500:]}
        run_dir = work / name
        ran = fsi(tree, "run", name, "--t-end", repr(RUN_END_S), "--out", str(run_dir), cwd=work)
        entry["run_status"] = ran.returncode
        if ran.returncode == 0:
            entry["summary"] = normalised(json.loads((run_dir / "summary.json").read_text()))
            entry["datasets"] = dataset_digests(run_dir / f"{name}.h5")
        else:
            entry["refusal"] = ran.stderr.strip()[-300:]
        figures[name] = entry
        print(f"{name}: recorded", flush=True)
    (out / "figures.json").write_text(json.dumps(figures, indent=1, sort_keys=True) + "\n")


def differences(a, b, where="", added=None) -> list[str]:
    """Each value of the first tree that the second lacks or computes
    otherwise; what only the second has goes into `added` (new output is
    not a change of what the first computed)."""
    if isinstance(a, dict) and isinstance(b, dict):
        found = []
        for key in sorted(set(a) | set(b)):
            if key not in b:
                found.append(f"{where}/{key}: missing from the second")
            elif key not in a:
                if added is not None:
                    added.append(f"{where}/{key}")
            else:
                found += differences(a[key], b[key], f"{where}/{key}", added)
        return found
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]", added)]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def compare(first: Path, second: Path) -> int:
    a = json.loads((first / "figures.json").read_text())
    b = json.loads((second / "figures.json").read_text())
    added: list[str] = []
    found = differences(a, b, added=added)
    for line in found:
        print(line)
    if added:
        print(f"only in the second ({len(added)}): " + ", ".join(added))
    compared = sum(len(e.get("datasets", {})) for e in a.values())
    print(f"{len(a)} names, {compared} HDF5 datasets: "
          + ("the same figures" if not found else f"{len(found)} differences"))
    return 1 if found else 0


def _bench_module(tree: Path) -> str:
    return "fsi.workflows.bench" if (tree / "fsi" / "workflows" / "bench").is_dir() else "fsi.bench"


def _measure(tree: Path, case: str, size: str, threads: int, steps: int) -> dict:
    environment = dict(os.environ, PYTHONPATH=str(tree))
    # run from the tree: `python -m` puts the working directory ahead of PYTHONPATH
    done = subprocess.run([sys.executable, "-m", _bench_module(tree), case, size, str(threads), str(steps)],
                          cwd=tree, env=environment, capture_output=True, text=True, timeout=1800)
    if done.returncode:
        sys.exit(done.stderr[-2000:])
    return json.loads(done.stdout.strip().splitlines()[-1])


def speed(first: Path, second: Path, rounds: int = 3) -> None:
    cases = (("dambreak2d", "medium", 400), ("dambreak3d", "medium", 60))
    for tree in (first, second):                      # compile into each tree's cache, out of the timings
        for case, size, _ in cases:
            _measure(tree, case, "small", 2, 1)
    best: dict = {}
    for _ in range(rounds):
        for case, size, steps in cases:
            for tree in (first, second):
                row = _measure(tree, case, size, 2, steps)
                key = (case, str(tree))
                if key not in best or row["particle_steps_per_s"] > best[key]["particle_steps_per_s"]:
                    best[key] = row
    print("| case | particles (fluid) | steps | A particle-steps/s | B particle-steps/s | B / A |")
    print("|---|---|---|---|---|---|")
    for case, size, steps in cases:
        a, b = best[(case, str(first))], best[(case, str(second))]
        print(f"| {case} {size} | {a['particles']} ({a.get('fluid_particles', '-')}) | {steps} | "
              f"{a['particle_steps_per_s']:.3e} | {b['particle_steps_per_s']:.3e} | "
              f"{b['particle_steps_per_s'] / a['particle_steps_per_s']:.3f} |")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "record":
        record(Path(sys.argv[2]).resolve(), Path(sys.argv[3]).resolve())
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
    elif len(sys.argv) in (4, 5) and sys.argv[1] == "speed":
        speed(Path(sys.argv[2]).resolve(), Path(sys.argv[3]).resolve(), int(sys.argv[4]) if len(sys.argv) == 5 else 3)
    else:
        sys.exit(__doc__)
