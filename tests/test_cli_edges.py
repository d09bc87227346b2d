"""Edges a new user found in the CLI: a failed ``trackopt drive`` printed its duration and energy
as answers, and ``--path`` errors named the file but not the flag."""

from __future__ import annotations

import json

import pytest

from trackopt.cli import main

#: A drive on a 5-degree plane with a 1 kW power cap: the profile breaks the power limit (failed).
DRIVE = """
name = "drive_edge"
[vehicle]
preset = "tang2017"
[soil]
preset = "dry_sand"
[terrain]
type = "plane"
slope_deg = 5.0
[start]
speed = 0.0
[objective]
type = "time"
[limits]
max_speed = 2.0
max_accel = 0.5
max_power = 1000
[path]
points = [[0, 0], [50, 0], [80, 20]]
"""


def _file(tmp_path, text, name="p.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def test_a_failed_drive_prints_no_duration_or_energy_as_answers(tmp_path, capsys):
    """It printed 'duration: 2877 s   energy: 1.702 MJ' (and 'driven in 2877 s' in the message)
    under 'status: failed', and the JSON held both numbers."""
    code = main(["drive", _file(tmp_path, DRIVE), "--json", "-"])
    cap = capsys.readouterr()
    assert code == 1
    assert "status: failed" in cap.err and "breaks drive power" in cap.err
    assert "duration:" not in cap.err and "energy:" not in cap.err and "MJ" not in cap.err
    assert "driven in" not in cap.err
    assert "profile (not a solution): duration" in cap.err and "no energy reported" in cap.err
    d = json.loads(cap.out)
    assert d["status"] == "failed" and d["trajectory_kind"] == "last iterate"
    assert d["energy"] is None and d["duration"] is None
    assert d["stats"]["duration_last_iterate"] > 0 and d["worst_margin"] < 0


def test_an_optimal_drive_still_prints_its_answers(tmp_path, capsys):
    code = main(["drive", _file(tmp_path, DRIVE.replace("max_power = 1000", ""))])
    out = capsys.readouterr().out
    assert code == 0 and "duration:" in out and "energy:" in out and "driven in" in out


@pytest.mark.parametrize("route, text", [
    ("nope.gpx", "--path nope.gpx: no such route file"),
    ("folder", "is a folder, not a route file"),
    ("r.txt", "unknown route format '.txt'"),
    ("one.csv", "the route has 1 point(s); need at least 2"),
])
def test_drive_path_errors_name_the_flag(tmp_path, capsys, monkeypatch, route, text):
    """'trackopt drive p.toml --path nope.gpx' said '/abs/nope.gpx: no such route file', and a
    bad route's content was reported under the problem file's name."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder").mkdir()
    (tmp_path / "r.txt").write_text("0 0\n1 1\n")
    (tmp_path / "one.csv").write_text("x,y\n0,0\n")
    code = main(["drive", _file(tmp_path, DRIVE), "--path", route])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"trackopt drive: error: --path {route}: "), err
    assert text in err, err
