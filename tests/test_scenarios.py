"""Every scenario runs from the command line into a run directory that holds
an HDF5 file, an XDMF index whose every reference resolves to a dataset of
the declared shape and type, a summary, and the PNGs of `fsi plot`."""
import json
import xml.etree.ElementTree as ElementTree

import h5py
import numpy as np
import pytest

from fsi.cli import main
from fsi.run.io import open_run
from fsi.run.registry import get_scenario, scenario_entries

SCENARIOS = ["car_park", "lamppost", "breakwater", "harbour", "offshore_platform"]

_NUMPY_KIND = {"Float": "f", "Int": "i", "UInt": "u", "Char": "i", "UChar": "u"}


def assert_xdmf_resolves(xdmf_path):
    """Each DataItem names FILE:/PATH of an existing dataset whose shape is
    the DataItem's Dimensions and whose type is its NumberType/Precision;
    each grid's Topology has as many elements as its geometry has points."""
    root = ElementTree.parse(xdmf_path).getroot()
    grids = root.findall(".//Grid[@GridType='Uniform']")
    assert grids, "the XDMF file indexes no frame"
    with h5py.File(xdmf_path.parent / root.find(".//DataItem").text.split(":")[0], "r") as h5:
        for grid in grids:
            points = int(grid.find("Topology").get("NumberOfElements"))
            for item in grid.iter("DataItem"):
                file_name, path = item.text.strip().split(":", 1)
                assert (xdmf_path.parent / file_name).exists()
                assert path in h5, f"{path} is referenced but missing"
                dataset = h5[path]
                shape = tuple(int(d) for d in item.get("Dimensions").split())
                assert dataset.shape == shape, path
                assert shape[0] == points, path
                assert dataset.dtype.kind == _NUMPY_KIND[item.get("NumberType")], path
                assert dataset.dtype.itemsize == int(item.get("Precision")), path
            assert grid.find("Time") is not None and float(grid.find("Time").get("Value")) >= 0.0


def test_every_scenario_is_registered_and_listed(capsys):
    assert set(SCENARIOS) <= set(scenario_entries())
    main(["list"])
    listing = capsys.readouterr().out
    for name in SCENARIOS:
        assert any(line.startswith(name + " ") and "scenario" in line for line in listing.splitlines())


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_runs_a_few_steps_into_a_complete_run_directory(name, tmp_path, capsys):
    entry = get_scenario(name)
    config = entry.config_type()
    scene = entry.build(config)
    # a handful of steps: the end time of about five acoustic steps
    p = scene.case.parameters
    few_steps = 5 * 0.2 * p.smoothing_length_m / p.sound_speed_m_s
    code = main(["run", name, "--out", str(tmp_path), "--t-end", f"{few_steps:.3g}",
                 "--output-interval", f"{few_steps / 2:.3g}"])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] >= 3
    assert summary["particles"] == scene.case.state.count
    # the run says where its time went: the phases and the rest add up to the whole
    assert set(summary["phase_shares"]) == {"neighbours", "fluid_forces", "integration", "coupling", "output",
                                            "open_boundaries", "other"}
    assert abs(sum(summary["phase_shares"].values()) - 1.0) < 1e-9
    assert summary["phase_shares"]["fluid_forces"] > 0
    with open_run(tmp_path) as h5:
        assert h5.attrs["status"] == "completed"
        assert json.loads(h5.attrs["config"])["particle_spacing_m"] == config.particle_spacing_m
        assert h5.attrs["dim"] == entry.dims[0]
        assert len(h5["frames"]) >= 2
        assert len(h5["series"]) == len(scene.measurements)
        for series in h5["series"].values():
            assert series["time_s"].shape[0] >= 2 and np.all(np.diff(series["time_s"][...]) > 0)
        if scene.case.bodies:
            bodies = h5["bodies"]
            steps = bodies["time_s"].shape[0]
            assert steps == summary["steps"] + 1            # t = 0 and every coupling step
            assert bodies["orientation_wxyz"].shape == (steps, len(scene.case.bodies), 4)
    assert_xdmf_resolves(tmp_path / f"{name}.xdmf")
    capsys.readouterr()
    assert main(["plot", str(tmp_path)]) == 0
    written = capsys.readouterr().out.split()
    assert str(tmp_path / "frames.png") in written
    for path in written:
        assert (tmp_path / path).stat().st_size > 5000


def test_car_park_cars_collide_and_the_stability_table_is_written(tmp_path):
    """The bore drives car0 into car1 by t = 0.6 s (first contact at about
    0.43 s); each car gets its row in stability.csv. Run at 1.5x the default
    dp (18 s against 44): measured, the first contact at 0.4301 s and the cars
    moving at 0.286 / 0.432 / 0.560 s, against 0.4300 and 0.288 / 0.432 /
    0.561 s at the default 5 mm."""
    from fsi.run.runner import run_scene
    from fsi.run.scene import configure
    entry = get_scenario("car_park")
    coarse = configure(entry, end_time_s=0.6, particle_spacing_m=1.5 * entry.config_type().particle_spacing_m)
    result = run_scene(entry.build(coarse), tmp_path)
    assert result.status == "completed"
    assert result.headline["car_pairs_in_contact"] >= 1
    assert result.headline["first_car_contact_s"] < 0.6
    rows = (tmp_path / "stability.csv").read_text().splitlines()
    assert len(rows) == 1 + 4
    cars = result.headline["cars"]
    assert cars[0]["moved_at_s"] < cars[1]["moved_at_s"] or np.isnan(cars[1]["moved_at_s"])
    assert cars[0]["criterion_says_unstable"] is True       # it moved: the flow exceeded the Shand limits


@pytest.mark.parametrize("arguments, message", [
    (["run", "no_such_scenario"], "unknown"),
    (["run", "car_park", "--dim", "3"], "runs in 2D"),
    (["run", "lamppost", "--dim", "2"], "runs in 3D"),
    (["run", "car_park", "--dp", "-0.01"], "--dp must be positive"),
    (["run", "car_park", "--t-end", "0"], "--t-end must be positive"),
    (["run", "car_park", "--kernel", "wendland"], "scheme options"),
    (["run", "car_park", "--adapter", "nonesuch"], "nonesuch"),
])
def test_bad_scenario_arguments_are_one_line_errors(arguments, message, capsys, tmp_path):
    assert main([*arguments, "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error and len(error.strip().splitlines()) == 1


def test_an_output_directory_that_cannot_be_written_is_refused(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["run", "harbour", "--out", str(blocker / "run"), "--t-end", "0.001"]) == 2
    assert "cannot be written" in capsys.readouterr().err


def test_a_scenario_script_runs_as_python_scenarios_name(tmp_path):
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, str(root / "scenarios" / "harbour.py"), "--t-end", "0.002",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "summary.json").read_text())["name"] == "harbour"
    assert "max_water_height_on_promenade_m" in done.stdout
