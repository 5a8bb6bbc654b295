"""Every name that `fsi list` prints runs as `fsi run NAME --t-end T --out
DIR` and continues with `--restart DIR`, each in a fresh process as a user
types it; a name that is not one run is refused before any compute, in one
line that points to `fsi validate`."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import fsi

#: a few steps of every case: the slowest (the rising block's 3D tank) takes about 15
END_TIME_S = 0.002


def fsi_command(*args, cwd):
    """`fsi ARGS` in a new process that imports the same fsi as this test
    (the installed package, or the checkout under `python -m pytest`)."""
    environment = dict(os.environ, PYTHONPATH=str(Path(fsi.__file__).resolve().parent.parent))
    return subprocess.run([sys.executable, "-m", "fsi", *args], cwd=cwd, env=environment,
                          capture_output=True, text=True, timeout=600)


def listed_names(tmp_path_factory) -> list[str]:
    listing = fsi_command("list", cwd=tmp_path_factory.mktemp("list"))
    assert listing.returncode == 0, listing.stderr
    return [line.split()[0] for line in listing.stdout.splitlines() if line.strip()]


def _names():
    """The names, read at collection from the same listing the CLI prints."""
    from fsi.run.registry import scenario_entries
    from fsi.validation import case_factories
    return [*scenario_entries(), *case_factories()]


def test_the_listing_is_every_scenario_and_case(tmp_path_factory):
    assert listed_names(tmp_path_factory) == _names()


@pytest.mark.parametrize("name", _names())
def test_every_listed_name_runs_and_restarts_or_is_refused_in_one_line(name, tmp_path):
    from fsi.validation import case_factories, get_case
    out = tmp_path / "run"
    first = fsi_command("run", name, "--t-end", str(END_TIME_S), "--out", str(out),
                        "--checkpoint-every-steps", "5", cwd=tmp_path)
    refusal = get_case(name).not_one_run if name in case_factories() else ""
    if refusal:
        assert first.returncode == 2
        lines = first.stderr.strip().splitlines()
        assert len(lines) == 1 and "not one run" in lines[0] and f"fsi validate {name}" in lines[0], first.stderr
        assert not out.exists()                                  # refused before anything was made
        again = fsi_command("run", name, "--restart", str(out), cwd=tmp_path)
        assert again.returncode == 2 and again.stderr.strip() == lines[0]
        return
    assert first.returncode == 0, first.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["sim_time_s"] >= END_TIME_S - 1e-9
    assert (out / "checkpoint.h5").is_file()
    steps = summary["steps"]
    later = fsi_command("run", name, "--restart", str(out), "--t-end", str(2 * END_TIME_S), cwd=tmp_path)
    assert later.returncode == 0, later.stderr[-3000:]
    assert "continuing" in later.stderr
    continued = json.loads((out / "summary.json").read_text())
    assert continued["status"] == "completed"
    assert continued["sim_time_s"] >= 2 * END_TIME_S - 1e-9
    assert continued["steps"] > steps
