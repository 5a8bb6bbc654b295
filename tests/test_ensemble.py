"""Ensembles on Dask: every member an ordinary run with its own directory,
one table of members x parameters x headline numbers, faults recorded
without stopping the others, resume without recomputing."""
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from fsi.workflows import ensemble
from fsi.cli import main
from fsi.config import ConfigError
from fsi.scenarios.car_park import CarParkConfig

#: a few steps of a coarse car park: enough to build, run, sample and summarise
SHARED = {"dp": 0.02, "end_time_s": 0.004}
GRID = {"reservoir_height_m": [0.15, 0.2], "flotation_depth_full_m": [0.5, 0.6]}


def test_a_grid_is_every_combination_and_a_latin_hypercube_fills_each_stratum_once():
    members = ensemble.grid("car_park", CarParkConfig, {"reservoir_height_m": ["0.1", "0.2", "0.3"],
                                                        "friction": ["0.3", "0.6"]})
    assert [tuple(m.parameters.values()) for m in members] == [
        (0.1, 0.3), (0.1, 0.6), (0.2, 0.3), (0.2, 0.6), (0.3, 0.3), (0.3, 0.6)]
    samples = ensemble.latin_hypercube("car_park", CarParkConfig, {"reservoir_height_m": (0.1, 0.3),
                                                                   "friction": (0.2, 0.8)}, 8, seed=3)
    for name, (low, high) in {"reservoir_height_m": (0.1, 0.3), "friction": (0.2, 0.8)}.items():
        values = np.array([m.parameters[name] for m in samples])
        strata = np.floor((values - low) / (high - low) * 8).astype(int)
        assert sorted(strata) == list(range(8))
    again = ensemble.latin_hypercube("car_park", CarParkConfig, {"reservoir_height_m": (0.1, 0.3),
                                                                 "friction": (0.2, 0.8)}, 8, seed=3)
    assert again == samples


@pytest.mark.parametrize("spec, message", [
    ({"wave_height": ["1"]}, "has no setting wave_height"),
    ({"filled_cars": ["maybe"]}, "filled_cars takes a bool"),
    ({"car_front_positions_m": ["1"]}, "cannot vary"),
    ({"reservoir_height_m": (0.1, 0.2)}, "needs --samples"),
])
def test_bad_parameters_are_refused_before_any_run(spec, message):
    with pytest.raises(ConfigError, match=message):
        ensemble.grid("car_park", CarParkConfig, spec)


def test_bad_command_lines(tmp_path, capsys):
    assert main(["ensemble", "car_park", "--param", "reservoir_height_m", "--out", str(tmp_path)]) == 2
    assert "NAME=V1,V2" in capsys.readouterr().err
    assert main(["ensemble", "car_park", "--param", "reservoir_height_m=0.1,0.2"]) == 2
    assert "--out DIR is required" in capsys.readouterr().err
    assert main(["ensemble", "--resume", str(tmp_path / "nothing")]) == 2
    assert "nothing to resume" in capsys.readouterr().err


@pytest.fixture(scope="module")
def local_client():
    from dask.distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_a_grid_ensemble_on_a_local_cluster_then_resume_runs_only_what_is_missing(tmp_path, local_client):
    out = tmp_path / "ens"
    table = ensemble.run("car_park", GRID, out, shared=SHARED, client=local_client)
    assert [row["status"] for row in table] == ["completed"] * 4
    assert [(row["reservoir_height_m"], row["flotation_depth_full_m"]) for row in table] == [
        (0.15, 0.5), (0.15, 0.6), (0.2, 0.5), (0.2, 0.6)]
    for row in table:
        run_dir = out / row["member"]
        summary = json.loads((run_dir / "summary.json").read_text())
        assert (run_dir / "car_park.h5").exists() and (run_dir / "car_park.xdmf").exists()
        assert row["particles"] == summary["particles"] and row["cars_moved"] == summary["headline"]["cars_moved"]
    # the higher reservoir holds more water: more particles in its members
    assert table[2]["particles"] > table[0]["particles"]
    on_disk = ensemble.read_table(out)
    assert [r["member"] for r in on_disk] == [r["member"] for r in table]
    assert (out / "ensemble_max_drift_full_m.png").exists()

    # one summary lost, one cut short mid-write: only those two run again
    (out / "member_0001" / "summary.json").unlink()
    (out / "member_0002" / "summary.json").write_text('{"status": "compl')
    untouched = {m: (out / m / "car_park.h5").stat().st_mtime_ns for m in ("member_0000", "member_0003")}
    again = ensemble.run(None, None, out, client=local_client, resume=True)
    assert [row["status"] for row in again] == ["completed"] * 4
    assert [row["attempts"] for row in again] == [0, 1, 1, 0]
    assert {m: (out / m / "car_park.h5").stat().st_mtime_ns for m in untouched} == untouched


def test_a_member_made_to_fail_is_recorded_and_the_others_finish(tmp_path, local_client):
    # a negative reservoir height is refused when that member's scene is built
    table = ensemble.run("car_park", {"reservoir_height_m": [0.15, -0.1, 0.2]}, tmp_path / "ens",
                         shared=SHARED, client=local_client, plots=False)
    assert [row["status"] for row in table] == ["completed", "failed", "completed"]
    assert "ConfigError" in table[1]["error"] and "reservoir_height_m must be positive" in table[1]["error"]
    assert table[1]["attempts"] == 1              # its own parameters' fault: no retry
    assert (tmp_path / "ens" / "member_0001" / "error.txt").exists()


def test_a_worker_killed_mid_ensemble_still_yields_every_member(tmp_path, local_client):
    shared = {"dp": 0.01, "end_time_s": 0.05}           # members of a few seconds, so one is running
    pids = local_client.run(os.getpid)
    killed = []

    def kill_a_busy_worker():
        deadline = time.time() + 120
        while time.time() < deadline and not killed:
            busy = [address for address, tasks in local_client.processing().items() if tasks]
            if busy:
                time.sleep(1.0)                          # into the member's run
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(busy[0])
            time.sleep(0.1)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    table = ensemble.run("car_park", {"flotation_depth_full_m": [0.5, 0.55, 0.6]}, tmp_path / "ens",
                         shared=shared, client=local_client, plots=False)
    killer.join()
    assert killed
    assert [row["status"] for row in table] == ["completed"] * 3, [row["error"] for row in table]


def test_the_command_against_a_dask_scheduler_and_worker_started_by_hand(tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    worker = None
    try:
        deadline = time.time() + 60
        while not scheduler_file.exists() and time.time() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  cwd=tmp_path)   # not the checkout: its fsi/ would shadow the installed one
        out = tmp_path / "ens"
        code = main(["ensemble", "car_park", "--param", "flotation_depth_full_m=0.5,0.6", "--dp", "0.02",
                     "--t-end", "0.004", "--scheduler", address, "--out", str(out)])
        assert code == 0
        rows = ensemble.read_table(out)
        assert [r["status"] for r in rows] == ["completed", "completed"]
        assert [r["flotation_depth_full_m"] for r in rows] == [0.5, 0.6]
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)


def test_an_ensemble_of_a_scene_file_of_ones_own(local_client, tmp_path):
    """A risk study's own scene, in a file outside the package: the members
    find it on the workers by its full path (kept in ensemble.json)."""
    from test_user_scene import SCENE_FILE
    scene = tmp_path / "study" / "my_column.py"
    scene.parent.mkdir()
    scene.write_text(SCENE_FILE)
    out = tmp_path / "ens"
    table = ensemble.run(str(scene), {"column_height_m": [0.15, 0.2]}, out, client=local_client, plots=False)
    assert [row["status"] for row in table] == ["completed", "completed"]
    assert [row["height_m"] for row in table] == [0.15, 0.2]
    assert json.loads((out / ensemble.MANIFEST).read_text())["scenario"] == str(scene.resolve())
