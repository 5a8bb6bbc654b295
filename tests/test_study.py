"""fsi study: one row per run, the chart of error against wall time with its
Pareto front; the plan and the front are exact, the runs are coarse."""
import csv

import pytest

from fsi.cli import main
from fsi.config import ConfigError
from fsi.workflows.study import StudyPoint, pareto_front, plan


def test_the_pareto_front_keeps_only_runs_that_nothing_beats_on_both_cost_and_error():
    points = [(1.0, 0.5), (2.0, 0.2), (3.0, 0.3), (4.0, 0.1), (0.5, 0.9), (2.0, 0.6)]
    assert pareto_front(points) == [4, 0, 1, 3]


def test_the_default_plan_has_three_resolutions_and_three_variants():
    points = plan("dambreak2d", None, None)
    assert len(points) >= 4
    assert [p.variant for p in points[:3]] == ["baseline"] * 3
    assert points[0].dp > points[1].dp > points[2].dp
    assert {p.variant for p in points[3:]} == {"wendland", "symplectic", "diffusion"}
    assert plan("dambreak2d", [0.01, 0.02], ["cubic", "mdbc"]) == [
        StudyPoint("cubic", 0.01), StudyPoint("cubic", 0.02), StudyPoint("mdbc", 0.01), StudyPoint("mdbc", 0.02)]
    with pytest.raises(ConfigError, match="unknown variant magic"):
        plan("dambreak2d", None, ["magic"])
    with pytest.raises(ConfigError, match="must be positive"):
        plan("dambreak2d", [-0.01], None)


def test_a_study_writes_its_table_and_chart(tmp_path, capsys):
    a = 0.05715
    code = main(["study", "dambreak2d", "--dp", f"{a / 6},{a / 8}", "--variants", "baseline,wendland",
                 "--out", str(tmp_path)])
    assert code == 0
    with open(tmp_path / "study.csv") as stream:
        rows = list(csv.DictReader(stream))
    assert [(r["variant"], float(r["dp"])) for r in rows] == [
        ("baseline", a / 6), ("baseline", a / 8), ("wendland", a / 6), ("wendland", a / 8)]
    for row in rows:
        assert row["status"] == "completed" and float(row["wall_s"]) > 0 and int(row["steps"]) > 0
        assert 0 <= float(row["front_error"]) < 1
    # finer runs hold more particles
    assert int(rows[1]["particles"]) > int(rows[0]["particles"])
    assert (tmp_path / "study_front_error.png").stat().st_size > 10_000
    assert "table:" in capsys.readouterr().out
