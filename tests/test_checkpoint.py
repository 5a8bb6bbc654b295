"""Nothing lost: a run continued from a checkpoint is the run that was not
interrupted; a run killed with SIGKILL leaves a file that opens and holds
every frame it finished; `fsi run --restart` completes it."""
import json
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from fsi.run import checkpoint
from fsi.build.case import CaseBuilder
from fsi.cli import main
from fsi.config import ConfigError, SPHParameters
from fsi.build.geometry import box_prism
from fsi.system import Simulation

STATE_FIELDS = ("position", "velocity", "density", "velocity_previous", "density_previous")


def box_in_a_dam_break(integrator):
    # a box that falls onto the floor (dry contact) and is then hit by the water
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0, integrator=integrator)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.3)).add_tank((0, 0, 0), (1.2, 0, 0.6))
    builder.add_body("box", box_prism(0.12, 0.08, (0.7, 0, 0.1)), density_kg_m3=400.0)
    return builder.build("box")


def by_identity(state):
    order = np.argsort(state.identity)
    return {name: getattr(state, name)[order] for name in STATE_FIELDS}


def continued_against_uninterrupted(tmp_path, adapter, integrator, total=700, at=333):
    whole = Simulation(box_in_a_dam_break(integrator), adapter=adapter)
    for _ in range(total):
        whole.step()
    first = Simulation(box_in_a_dam_break(integrator), adapter=adapter)
    for _ in range(at):
        first.step()
    checkpoint.save(tmp_path / checkpoint.FILE_NAME, first, {"name": "box"}, [])
    continued = Simulation(box_in_a_dam_break(integrator), adapter=adapter)
    checkpoint.restore(continued, checkpoint.load(tmp_path))
    assert continued.step_count == at and continued.time_s == first.time_s
    for _ in range(total - at):
        continued.step()
    return whole, continued


@pytest.mark.parametrize("integrator", ["verlet", "symplectic"])
def test_a_continued_run_equals_the_uninterrupted_one_bit_for_bit_on_the_builtin_backend(tmp_path, integrator):
    whole, continued = continued_against_uninterrupted(tmp_path, "builtin", integrator)
    assert continued.time_s == whole.time_s
    a, b = by_identity(whole.state), by_identity(continued.state)
    for name in STATE_FIELDS:
        assert np.array_equal(a[name], b[name]), name
    body_a, body_b = whole.coupling.states[0], continued.coupling.states[0]
    assert np.array_equal(body_a.position_m, body_b.position_m)
    assert np.array_equal(body_a.linear_velocity_m_s, body_b.linear_velocity_m_s)
    # it went somewhere: landed on the floor, then moved by the water
    assert body_a.position_m[2] < 0.1 - 0.02


def test_a_continued_mdbc_run_equals_the_uninterrupted_one_bit_for_bit(tmp_path):
    """The continued run builds its ghost list (fsi.sph.ghost_list) from the
    positions the checkpoint kept, which the uninterrupted run built it
    from: the same rows, and the same state, bit for bit."""
    def dam_break():
        p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0, wall_treatment="mdbc",
                          mdbc_slip="free_slip")
        return CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.3)).add_tank((0, 0, 0), (1.2, 0, 0.6)).build("d")
    whole = Simulation(dam_break())
    for _ in range(400):
        whole.step()
    first = Simulation(dam_break())
    for _ in range(177):
        first.step()
    checkpoint.save(tmp_path / checkpoint.FILE_NAME, first, {"name": "d"}, [])
    continued = Simulation(dam_break())
    checkpoint.restore(continued, checkpoint.load(tmp_path))
    kept, rebuilt = first.ghost_list, continued.ghost_list
    assert rebuilt.builds == 1 and np.array_equal(rebuilt.counts, kept.counts)
    assert np.array_equal(rebuilt.partners[:kept.row_start[-1]], kept.partners[:kept.row_start[-1]])
    for _ in range(400 - 177):
        continued.step()
    assert whole.ghost_list.builds > 1          # the uninterrupted run's list was reused between builds
    a, b = by_identity(whole.state), by_identity(continued.state)
    for name in STATE_FIELDS:
        assert np.array_equal(a[name], b[name]), name


def test_a_continued_run_on_pybullet_stays_within_a_tenth_of_a_millimetre(tmp_path):
    # PyBullet is reset from each body's pose and velocity; its contact
    # solver's warm-start cache is not part of its public state, so the
    # continued contact may differ slightly (measured: 0 here, bound 1e-4 m)
    whole, continued = continued_against_uninterrupted(tmp_path, "pybullet", "verlet")
    body_a, body_b = whole.coupling.states[0], continued.coupling.states[0]
    assert np.abs(body_a.position_m - body_b.position_m).max() < 1e-4
    a, b = by_identity(whole.state), by_identity(continued.state)
    assert np.abs(a["position"] - b["position"]).max() < 1e-4


def test_a_missing_or_foreign_checkpoint_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(ConfigError, match="holds no checkpoint"):
        checkpoint.load(tmp_path)
    assert main(["run", "dambreak2d", "--restart", str(tmp_path)]) == 2
    assert "holds no checkpoint" in capsys.readouterr().err
    simulation = Simulation(box_in_a_dam_break("verlet"))
    checkpoint.save(tmp_path / checkpoint.FILE_NAME, simulation, {"kind": "validation", "name": "box"}, [])
    assert main(["run", "dambreak2d", "--restart", str(tmp_path)]) == 2
    assert "is a run of 'box', not 'dambreak2d'" in capsys.readouterr().err
    assert main(["run", "dambreak2d", "--restart", str(tmp_path), "--dp", "0.01"]) == 2
    assert "drop --dp" in capsys.readouterr().err
    assert main(["run", "box", "--restart", str(tmp_path)]) == 2
    assert "unknown scenario or validation case 'box'" in capsys.readouterr().err


COMMAND = [sys.executable, "-m", "fsi.cli", "run", "dambreak2d", "--dp", "0.00714375", "--t-end", "0.3",
           "--output-interval", "0.01", "--checkpoint-every-steps", "100"]


def frames_listed_in_xdmf(run_dir):
    text = (run_dir / "dambreak2d.xdmf").read_text()
    return text.count('<Grid Name="frame ')


def check_whole_frames(path, at_least):
    """The file opens; its frames are numbered 0..k-1, each with every dataset
    whole and of one length; at least `at_least` of them."""
    with h5py.File(path, "r") as f:
        keys = sorted(f["frames"])
        assert keys == [f"{i:06d}" for i in range(len(keys))]
        assert len(keys) >= at_least
        times = []
        for key in keys:
            frame = f["frames"][key]
            n = frame["position"].shape[0]
            for name in ("position", "velocity", "density", "pressure", "kind", "group", "identity"):
                data = frame[name][...]
                assert data.shape[0] == n and np.all(np.isfinite(data))
            times.append(frame.attrs["time_s"])
        assert np.all(np.diff(times) > 0)
        return times


def test_sigkill_at_any_moment_keeps_every_finished_frame_and_restart_completes_the_run(tmp_path):
    reference = tmp_path / "uninterrupted"
    # cwd away from the checkout: `python -m` puts the working directory first on
    # sys.path, and the source tree's fsi/ is not the installed package
    subprocess.run(COMMAND + ["--out", str(reference)], check=True, capture_output=True, cwd=tmp_path)
    run_dir = tmp_path / "killed"
    kills = 0
    for delay in (0.4, 1.3, 2.1):
        # each kill lands somewhere else: computing, writing a frame, writing a checkpoint
        if run_dir.exists():
            command = [sys.executable, "-m", "fsi.cli", "run", "dambreak2d", "--restart", str(run_dir),
                       "--checkpoint-every-steps", "100"]
        else:
            command = COMMAND + ["--out", str(run_dir)]
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
        started = time.time()
        while not (run_dir / "dambreak2d.xdmf").exists() and time.time() - started < 120:
            time.sleep(0.05)                        # the run is up: it has written its first frame
        time.sleep(delay)
        listed = frames_listed_in_xdmf(run_dir) if (run_dir / "dambreak2d.xdmf").exists() else 0
        process.send_signal(signal.SIGKILL)
        process.wait()
        if process.returncode == 0:
            break                                   # finished before the kill: nothing more to test here
        kills += 1
        check_whole_frames(run_dir / "dambreak2d.h5", listed)
        if not (run_dir / checkpoint.FILE_NAME).exists():
            import shutil
            shutil.rmtree(run_dir)                  # killed before its first checkpoint: start again
    assert kills >= 2
    if not (run_dir / checkpoint.FILE_NAME).exists():
        subprocess.run(COMMAND + ["--out", str(run_dir)], check=True, capture_output=True, cwd=tmp_path)
    else:
        assert main(["run", "dambreak2d", "--restart", str(run_dir)]) == 0
    times = check_whole_frames(run_dir / "dambreak2d.h5", 31)
    reference_times = check_whole_frames(reference / "dambreak2d.h5", 31)
    assert times == reference_times
    with h5py.File(run_dir / "dambreak2d.h5") as f, h5py.File(reference / "dambreak2d.h5") as g:
        assert f.attrs["status"] == "completed"
        last = sorted(f["frames"])[-1]
        order_f = np.argsort(f["frames"][last]["identity"][...])
        order_g = np.argsort(g["frames"][last]["identity"][...])
        # same thread count, same arithmetic: the killed-and-continued run is the uninterrupted one
        assert np.array_equal(f["frames"][last]["position"][...][order_f], g["frames"][last]["position"][...][order_g])
        assert np.array_equal(f["series/dambreak2d/time_s"][...], g["series/dambreak2d/time_s"][...])
    summary = json.loads((run_dir / "summary.json").read_text())
    expected = json.loads((reference / "summary.json").read_text())["metrics"]
    assert json.dumps(summary["metrics"]) == json.dumps(expected)      # NaN where the case has no value


def test_a_scenario_run_continues_from_its_checkpoint_and_extends_to_a_later_end(tmp_path):
    """`fsi run harbour --restart DIR --t-end T` rebuilds the scene from the
    checkpoint's config, changes only the end time, and lands where a run
    straight to T lands: the same last frame, the same instrument rows."""
    short, whole = tmp_path / "short", tmp_path / "whole"
    common = ["--output-interval", "0.005", "--checkpoint-every-steps", "50"]
    assert main(["run", "harbour", "--out", str(short), "--t-end", "0.01", *common]) == 0
    assert main(["run", "harbour", "--restart", str(short), "--t-end", "0.02"]) == 0
    assert main(["run", "harbour", "--out", str(whole), "--t-end", "0.02", *common]) == 0
    with h5py.File(short / "harbour.h5") as f, h5py.File(whole / "harbour.h5") as g:
        assert f.attrs["status"] == "completed"
        assert check_whole_frames(short / "harbour.h5", 5) == check_whole_frames(whole / "harbour.h5", 5)
        last = sorted(g["frames"])[-1]
        continued, straight = f["frames"][last], g["frames"][last]
        assert np.array_equal(continued["position"][...][np.argsort(continued["identity"][...])],
                              straight["position"][...][np.argsort(straight["identity"][...])])
        for name in g["series"]:
            assert np.array_equal(f["series"][name]["time_s"][...], g["series"][name]["time_s"][...]), name
    summary = json.loads((short / "summary.json").read_text())
    assert summary["sim_time_s"] >= 0.02
    assert summary["headline"] == json.loads((whole / "summary.json").read_text())["headline"]
