"""A user's own scene is a first-class citizen: a file or an importable
module runs, restarts and (tests/test_ensemble.py) makes an ensemble exactly
as a shipped scenario does, and the registries find shipped scenes and
cases by entry point, as they find backends."""
import json
import textwrap

import pytest

from fsi.cli import main
from fsi.config import ConfigError
from fsi.run.registry import get_scenario, scenario_entries
from fsi.validation import case_factories

SCENE_FILE = textwrap.dedent('''
    """A water column of my own: the smallest scene a user writes."""
    from dataclasses import dataclass

    from fsi.build.case import CaseBuilder
    from fsi.config import SPHParameters, dam_break_sound_speed
    from fsi.run.scene import Scene, ScenarioEntry


    @dataclass(frozen=True)
    class ColumnConfig:
        particle_spacing_m: float = 0.02     # [m]
        end_time_s: float = 0.004            # [s]
        column_height_m: float = 0.2         # [m]


    def build(config: ColumnConfig) -> Scene:
        parameters = SPHParameters(dim=2, particle_spacing_m=config.particle_spacing_m,
                                   sound_speed_m_s=dam_break_sound_speed(config.column_height_m))
        builder = CaseBuilder(parameters).add_fluid_block((0, 0, 0), (0.2, 0, config.column_height_m))
        builder.add_tank((0, 0, 0), (0.6, 0, 0.4))
        return Scene("my_column", builder.build("my_column"), config, config.end_time_s,
                     output_interval_s=0.002, sample_interval_s=0.001,
                     summarise=lambda record: {"steps_taken": record.summary.steps,
                                               "height_m": config.column_height_m})


    SCENARIO = ScenarioEntry("my_column", "a column of my own", ColumnConfig, build)
''')


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scenes" / "my_column.py"
    path.parent.mkdir()
    path.write_text(SCENE_FILE)
    return path


def test_a_scene_file_runs_and_restarts_like_a_shipped_scenario(scene_file, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(scene_file), "--out", str(out), "--checkpoint-every-steps", "5"]) == 0
    first = json.loads((out / "summary.json").read_text())
    assert first["name"] == "my_column" and first["status"] == "completed"
    assert first["headline"]["steps_taken"] == first["steps"] > 0
    assert (out / "my_column.h5").is_file() and (out / "checkpoint.h5").is_file()
    # --restart needs no name: the checkpoint says where the scene came from
    assert main(["run", "--restart", str(out), "--t-end", "0.008"]) == 0
    later = json.loads((out / "summary.json").read_text())
    assert later["sim_time_s"] >= 0.008 - 1e-9 and later["steps"] > first["steps"]
    assert "continuing" in capsys.readouterr().err
    # and with the file named again
    assert main(["run", str(scene_file), "--restart", str(out), "--t-end", "0.012"]) == 0
    assert json.loads((out / "summary.json").read_text())["sim_time_s"] >= 0.012 - 1e-9


def test_a_scene_in_an_importable_module_runs_by_module_and_attribute(scene_file, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(scene_file.parent))
    entry = get_scenario("my_column:SCENARIO")
    assert entry.name == "my_column" and entry.source == "my_column:SCENARIO"
    out = tmp_path / "module_run"
    assert main(["run", "my_column:SCENARIO", "--out", str(out), "--dp", "0.025"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dp"] == 0.025 and summary["headline"]["height_m"] == 0.2


def test_the_run_of_a_scene_file_is_the_run_of_the_same_scene_by_module(scene_file, tmp_path, monkeypatch):
    """The two ways of naming it build the same scene: equal particles, steps and frames."""
    monkeypatch.syspath_prepend(str(scene_file.parent))
    assert main(["run", str(scene_file), "--out", str(tmp_path / "a")]) == 0
    assert main(["run", "my_column:SCENARIO", "--out", str(tmp_path / "b")]) == 0
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in "ab")
    assert (a["particles"], a["steps"], a["sim_time_s"]) == (b["particles"], b["steps"], b["sim_time_s"])


@pytest.mark.parametrize("source, message", [
    ("no/such/scene.py", "scene file 'no/such/scene.py' does not exist"),
    ("no_such_module_anywhere:SCENE", "cannot import 'no_such_module_anywhere'"),
    ("json:SCENARIO", "json has no ScenarioEntry 'SCENARIO'"),
])
def test_a_scene_that_cannot_be_found_is_refused_in_one_line(source, message, capsys):
    assert main(["run", source, "--t-end", "0.001"]) == 2
    error = capsys.readouterr().err.strip()
    assert message in error and len(error.splitlines()) == 1


def test_a_file_without_a_scenario_entry_is_refused(tmp_path, capsys):
    path = tmp_path / "empty_scene.py"
    path.write_text("x = 1\n")
    with pytest.raises(ConfigError, match="has no SCENARIO"):
        get_scenario(str(path))


def test_shipped_scenes_and_cases_are_found_by_entry_point():
    """The registries read the entry-point groups fsi.scenarios and
    fsi.validation (pyproject.toml); the library imports no scene itself."""
    from importlib.metadata import entry_points
    assert {p.name for p in entry_points(group="fsi.scenarios")} == set(scenario_entries())
    assert {p.name for p in entry_points(group="fsi.validation")} == set(case_factories())
    assert {"car_park", "lamppost", "offshore_platform"} <= set(scenario_entries())
    assert {"dambreak2d", "hydrostatic3d", "adapter_swap"} <= set(case_factories())
    assert all(entry.source == name for name, entry in scenario_entries().items())
