"""Edges a new user found in the CLI: a failed ``trackopt drive`` printed its duration and energy
as answers, and ``--path`` errors named the file but not the flag."""

from __future__ import annotations

import json

import pytest

from _problems import DRIVE_PLANE

from trackopt.cli import main

#: A drive on a 5-degree plane with a 1 kW power cap: the profile breaks the power limit (failed).
DRIVE = DRIVE_PLANE + "max_power = 1000\n[path]\npoints = [[0, 0], [50, 0], [80, 20]]\n"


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


def _track(n=5, speed=2.0):
    import numpy as np

    z = np.zeros(n)
    return dict(t=np.linspace(0, 4, n), x=z, y=z, heading=z, slope=z + 0.26, speed=z + speed)


def test_a_transient_slip_margin_is_not_called_per_weight():
    """The firm turn at 20 intervals said the re-check 'breaks slip of the right track ... by
    5.4e-11 (per weight; ...)': the slip margin is a squared speed per speed cap squared."""
    import numpy as np

    from trackopt.solvers.postprocess import QUASI_STEADY, _status
    from trackopt.solvers.transient.result import WORDING

    tr = _track()
    held = dict(traction_right=np.full(5, 0.2), slip_right=np.full(5, 0.05))
    fine = dict(traction_right=np.full(5, 0.2), slip_right=np.array([0.05, 0.05, -5e-4, 0.05, 0.05]))
    stats = dict(return_status="Solve_Succeeded", iterations=10, intervals=20)
    status, msg, _ = _status(None, stats, held, tr, fine, tr, WORDING)
    assert status == "optimal" and "within tolerance" in msg
    assert "per weight" not in msg
    assert "by 0.0005 ((m/s)^2 per speed cap squared; accepted up to 0.001)" in msg, msg
    # a broken traction limit still says per weight, in both wordings
    fine["traction_right"] = np.array([0.2, -2e-4, 0.2, 0.2, 0.2])
    fine["slip_right"] = np.full(5, 0.05)
    assert "by 0.0002 (per weight; accepted" in _status(None, stats, held, tr, fine, tr, WORDING)[1]
    held.pop("slip_right"), fine.pop("slip_right")
    assert "by 0.0002 (per weight; accepted" in _status(None, stats, held, tr, fine, tr,
                                                        QUASI_STEADY)[1]


def test_a_broken_power_limit_names_its_scale(tmp_path, capsys):
    """The power margin is per weight times the speed cap, not per weight."""
    code = main(["drive", _file(tmp_path, DRIVE)])
    out = capsys.readouterr().out
    assert code == 1 and "breaks drive power" in out
    assert "(W per (weight x speed cap); accepted 1e-06)" in out and "per weight;" not in out


def test_the_steady_turn_checks_word_a_margin_in_its_limits_unit(monkeypatch):
    """The turn envelope and the steady-turn check said "per weight" whatever the limit; they
    take the unit from ``TRANSIENT_LIMIT_UNIT`` (traction, their limit here, is per weight)."""
    from pathlib import Path

    import trackopt
    from trackopt.limits import TRANSIENT_LIMIT_UNIT
    from trackopt.solvers.transient import turn_envelope
    from trackopt.solvers.transient.steady_check import CHECKED

    assert all(n in TRANSIENT_LIMIT_UNIT for n in CHECKED)
    p = trackopt.load_problem(Path(__file__).resolve().parents[1] / "problems"
                              / "transient_turn_soft.toml")
    monkeypatch.setattr(turn_envelope, "TRANSIENT_LIMIT_UNIT",
                        {**TRANSIENT_LIMIT_UNIT, **{n: f"furlongs of {n}" for n in CHECKED}})
    c = turn_envelope.check_turn_envelope(p)
    assert c.stats["limit"].startswith("traction")   # per weight, as before
    assert f" furlongs of {c.stats['limit']}) unless wider" in c.message, c.message


def test_an_infeasible_drive_says_its_profile_is_partial(tmp_path, capsys):
    """An infeasible drive's trajectory is the admissible profile up to the stretch that cannot
    be driven; its JSON said trajectory_kind "solution"."""
    text = DRIVE_PLANE + "max_curvature = 0.05\n[path]\npoints = [[0, 0], [10, 0], [10, 10]]\n"
    code = main(["drive", _file(tmp_path, text), "--json", "-"])
    cap = capsys.readouterr()
    assert code == 1 and "status: infeasible" in cap.err and "curvature cap" in cap.err, cap.err
    d = json.loads(cap.out)
    assert d["status"] == "infeasible" and d["trajectory_kind"] == "partial profile"
    assert d["energy"] is None and d["duration"] is None
    assert d["trajectory"]["s"][-1] <= d["stats"]["infeasible"]["s_from"] + 1e-9
