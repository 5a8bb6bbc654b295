"""What a new user tripped on: each gives an error that names the problem, or
does what it says."""
import json

import h5py
import numpy as np
import pytest

from fsi.cli import main
from fsi.config import RunControl
from fsi.run.scene import RunRecord
from fsi.sph.guards import GuardLimits
from fsi.system import RunSummary
from fsi.validation import get_case


def test_plot_of_a_missing_directory_says_there_is_no_run(capsys, tmp_path):
    assert main(["plot", str(tmp_path / "no" / "such")]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("fsi plot: error: no run at") and "cannot write" not in error


def test_plot_of_a_directory_without_a_run_file_says_so(capsys, tmp_path):
    (tmp_path / "notes.txt").write_text("not a run")
    assert main(["plot", str(tmp_path)]) == 2
    assert "is not a run directory" in capsys.readouterr().err


def test_plot_of_a_file_that_is_not_hdf5_says_so(capsys, tmp_path):
    (tmp_path / "run.h5").write_text("not hdf5")
    assert main(["plot", str(tmp_path)]) == 2
    assert "is not a readable HDF5 run file" in capsys.readouterr().err


def test_run_control_takes_no_guards_the_simulation_holds_them():
    """The limits are the Simulation's; a run's control that accepted them
    and ignored them was a trap."""
    with pytest.raises(TypeError, match="guards"):
        RunControl(end_time_s=1.0, guards=GuardLimits(min_time_step_s=1.0))


def _dambreak3d_judged(leaked: int, removed: int):
    case = get_case("dambreak3d")
    built = case.build(case.default_dp() * 2)
    recorder = case.recorder(built)
    end = case.end_time_s()
    for time_s, front in ((0.0, 0.1), (end, 0.5)):
        recorder.rows.append({"time_s": time_s, "front_m": front})
    summary = RunSummary(steps=10, sim_time_s=end, wall_s=1.0, removed_fluid=removed, leaked_fluid=leaked)
    verdict = case.judge(RunRecord(built, summary, {}, {}, None, recorder))
    return verdict.metrics, verdict.reference, verdict.passed


def test_dambreak3d_reports_the_leak_count_as_leaked_and_the_removed_fluid_apart():
    metrics, reference, passed = _dambreak3d_judged(leaked=3, removed=0)
    assert metrics["leaked"] == 3 and metrics["removed_fluid"] == 0 and not passed
    metrics, _, passed = _dambreak3d_judged(leaked=0, removed=2)
    assert metrics["leaked"] == 0 and metrics["removed_fluid"] == 2 and not passed
    assert "leaked" in reference and "removed_fluid" in reference


def test_a_run_records_what_its_fluid_stands_for(capsys, tmp_path):
    """fsi run at a dp that does not divide the column: the particles that
    fit, and the run's file and summary say how much water they are."""
    assert main(["run", "dambreak2d", "--out", str(tmp_path), "--dp", "0.007", "--t-end", "0.002"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    block = get_case("dambreak2d").build(0.007).fluid_blocks[0]
    filled = block.volume_m3(2)
    assert filled < block.volume_m3(2, filled=False)           # 0.05715 m is 8.16 dp: 8 fit
    assert summary["fluid_volume_m3"] == pytest.approx(filled, rel=1e-6)
    with h5py.File(tmp_path / "dambreak2d.h5", "r") as run:
        assert run.attrs["fluid_mass_kg"] == pytest.approx(1000.0 * filled, rel=1e-6)
        assert run.attrs["fluid_particles"] == round(filled / 0.007 ** 2)
        assert np.isclose(run.attrs["fluid_volume_m3"], filled, rtol=1e-6)


def test_advise_on_a_comparison_of_runs_is_refused_before_any_compute(capsys):
    assert main(["advise", "adapter_swap", "--target", "swap_position_error=0.05"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "no error metric" in lines[0]


def test_still_water_at_a_dp_that_does_not_divide_the_tank_is_judged_against_the_water_it_holds():
    """hydrostatic2d at dp = 0.0375 m: 26 cells fill 0.975 m of the 1 m tank
    and depth. Its hydrostatic start must read an error near zero at t = 0;
    judged against the asked 1 m it would read 0.025."""
    from fsi.system import Simulation
    case = get_case("hydrostatic2d")
    built = case.build(0.0375)
    recorder = case.recorder(built)
    recorder(Simulation(built))
    assert recorder.rows[0]["pressure_error"] < 0.002
    assert recorder.rows[0]["leaked"] == 0


def test_the_wall_pressure_gauge_stands_on_the_wall_as_built():
    """lobovsky2d at dp = 4.5 mm: 357 cells fill 1.6065 m of the 1.61 m tank;
    the sensor sits h from that wall, not inside it."""
    case = get_case("lobovsky2d")
    built = case.build(0.0045)
    wall = built.containers[0].inner_upper_m[0]
    assert wall == pytest.approx(357 * 0.0045)
    assert case.sensor_point(built)[0, 0] == pytest.approx(wall - built.parameters.smoothing_length_m)
