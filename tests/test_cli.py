"""The command line keeps its contracts: validate --json, run --out, clear errors."""
import json

import numpy as np
import pytest

from fsi.cli import main
from fsi.run.io import open_run

A = 0.05715


def test_validate_json_contract(capsys, tmp_path):
    code = main(["validate", "dambreak2d", "--dp", str(A / 10), "--t-end", "0.05", "--json",
                 "--plot", str(tmp_path / "front.png")])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("name", "dp", "dim", "particles", "steps", "sim_time_s", "wall_s", "metrics", "reference", "passed"):
        assert key in result
    assert result["name"] == "dambreak2d" and result["dim"] == 2
    assert result["sim_time_s"] == pytest.approx(0.05, abs=1e-3)
    # the run stops before the experiment's last points: those metrics are absent (null), not invented
    assert result["metrics"]["front_error"] is None and result["passed"] is False
    assert (tmp_path / "front.png").stat().st_size > 1000


def test_run_writes_hdf5_frames_and_summary(capsys, tmp_path):
    code = main(["run", "dambreak2d", "--out", str(tmp_path), "--dp", str(A / 10), "--t-end", "0.02",
                 "--output-interval", "0.005"])
    assert code == 0
    with open_run(tmp_path / "dambreak2d.h5") as f:
        assert f.attrs["status"] == "completed"
        assert json.loads(f.attrs["parameters"])["dim"] == 2
        frames = sorted(f["frames"])
        assert len(frames) == 5
        times = [f["frames"][name].attrs["time_s"] for name in frames]
        assert times[0] == 0.0 and times[-1] == pytest.approx(0.02, abs=1e-3)
        last = f["frames"][frames[-1]]
        n = last["position"].shape[0]
        assert last["velocity"].shape == (n, 3) and last["pressure"].shape == (n,)
        first = f["frames"][frames[0]]
        fluid_mass = [frame["mass"][frame["kind"][...] == 0].sum() for frame in (first, last)]
        assert fluid_mass[1] == pytest.approx(fluid_mass[0]) and fluid_mass[0] > 0
        assert np.abs(last["velocity"][...]).max() > 0
        assert "time_s" in f["series"]["dambreak2d"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["steps"] > 0


def test_unknown_case_and_bad_dp_are_clear_errors(capsys):
    assert main(["validate", "no_such_case"]) == 2
    assert "unknown validation case 'no_such_case'" in capsys.readouterr().err
    assert main(["validate", "dambreak2d", "--dp", "-1"]) == 2
    assert "--dp must be positive" in capsys.readouterr().err
    assert main(["validate", "dambreak2d", "--dp", "0.2"]) == 2        # wider than the 57 mm column
    assert "thinner than dp" in capsys.readouterr().err


def test_bad_bench_arguments_are_clear_errors_before_any_measurement(capsys):
    assert main(["bench", "--cases", "dambreak9d"]) == 2
    assert "unknown benchmark case 'dambreak9d'" in capsys.readouterr().err
    assert main(["bench", "--repeats", "0"]) == 2
    assert "--repeats takes a positive count" in capsys.readouterr().err
    assert main(["bench", "--wall", "dbc,gdbc"]) == 2
    assert "unknown wall treatment 'gdbc' for --wall" in capsys.readouterr().err


def test_the_gpu_path_without_a_gpu_is_one_line_naming_what_is_missing(capsys, monkeypatch, tmp_path):
    """No GPU and no simulator: `fsi bench --device gpu` and `fsi run
    --device gpu` say so before anything is measured or run; a case the GPU
    path does not run is refused naming what it has."""
    from numba import cuda
    monkeypatch.setattr(cuda, "is_available", lambda: False)
    assert main(["bench", "--device", "gpu", "--cases", "dambreak2d"]) == 2
    assert "no CUDA GPU is available" in capsys.readouterr().err
    out = tmp_path / "run"
    assert main(["run", "dambreak2d", "--dp", "0.05", "--t-end", "0.001", "--device", "gpu", "--out", str(out)]) == 2
    assert "no CUDA GPU is available" in capsys.readouterr().err
    assert not out.exists()                                   # refused before anything was made
    monkeypatch.setattr(cuda, "is_available", lambda: True)
    assert main(["run", "floating_box2d", "--dp", "0.05", "--t-end", "0.001", "--device", "gpu",
                 "--out", str(out)]) == 2
    assert "what the GPU path does not run yet: free bodies" in capsys.readouterr().err


def test_list_names_every_case(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("dambreak2d", "hydrostatic2d", "hydrostatic3d", "lobovsky2d", "dambreak3d"):
        assert name in out


def test_list_marks_the_cases_whose_data_cannot_judge_and_only_those(capsys):
    assert main(["list"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line.strip()}
    marked = {name for name, line in lines.items() if "[reported: the data's set-up is incomplete:" in line}
    assert marked == {"buoyant_block_rising", "block_sinking", "cylinder_entry"}
    assert "1000 kg/m^3" in lines["cylinder_entry"] and "energy bound" in lines["buoyant_block_rising"]


def test_unwritable_output_is_a_clear_error(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    assert main(["run", "dambreak2d", "--out", str(blocker / "sub"), "--dp", str(A / 10), "--t-end", "0.001"]) == 2
    assert "cannot be written: Not a directory" in capsys.readouterr().err


def test_unknown_backend_is_refused_before_any_compute(capsys):
    assert main(["validate", "floating_box2d", "--adapter", "nosuch"]) == 2
    message = capsys.readouterr().err
    assert "unknown rigid-body backend 'nosuch'" in message and "builtin" in message


@pytest.mark.parametrize("adapter", ["builtin", "pybullet"])
def test_a_body_case_runs_on_either_backend(capsys, tmp_path, adapter):
    pytest.importorskip(adapter if adapter != "builtin" else "fcl")
    code = main(["run", "floating_box2d", "--out", str(tmp_path), "--dp", "0.02", "--t-end", "0.05",
                 "--adapter", adapter])
    assert code == 0
    with open_run(tmp_path / "floating_box2d.h5") as f:
        box_z = f["series"]["floating_box2d"]["box_z_m"][:]
    assert box_z[-1] < box_z[0]            # released above its equilibrium draft... it sinks in


def test_a_part_of_a_case_of_several_runs_runs_alone_and_a_wrong_part_is_refused(capsys):
    assert main(["validate", "floating_section_decay", "--part", "roll", "--dp", "0.05", "--t-end", "0.02",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result["notes"]) == {"roll"} and "roll_period_error" in result["metrics"]
    assert "heave_period_error" not in result["metrics"]
    assert main(["validate", "floating_section_waves", "--part", "T9.9"]) == 2
    assert "has no part 'T9.9'; its parts: T1.158, T0.897, T0.634" in capsys.readouterr().err
    assert main(["validate", "dambreak2d", "--part", "heave"]) == 2
    assert "dambreak2d is not made of named runs; --part is for floating_section_decay" in capsys.readouterr().err
