"""`trackopt solve` and `trackopt check`: exit codes (0 optimal, 1 infeasible/failed, 2 bad
input), the printed summary, the JSON/CSV/plot outputs, and one-line messages for bad files."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from _problems import plane_climb
from trackopt.cli import main

ROOT = Path(__file__).resolve().parents[1]
GOOD = plane_climb()

ARRAYS = ("t", "x", "y", "yaw", "speed", "curvature", "accel", "heading", "slope", "F_left",
          "F_right", "Fmax_left", "Fmax_right", "W_left", "W_right", "power_left", "power_right",
          "cumulative_energy", "traction_margin_left", "traction_margin_right",
          "side_slide_margin", "rollover_margin_left", "rollover_margin_right")


def _file(tmp_path, text, name="p.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def test_solve_writes_json_csv_and_plot(tmp_path, capsys):
    out_json, out_csv, out_png = tmp_path / "r.json", tmp_path / "r.csv", tmp_path / "r.png"
    code = main(["solve", _file(tmp_path, GOOD), "--json", str(out_json), "--csv", str(out_csv),
                 "--plot", str(out_png)])
    text = capsys.readouterr().out
    assert code == 0
    for word in ("status: optimal", "energy:", "duration:", "worst margin:", "s solve"):
        assert word in text
    data = json.loads(out_json.read_text())
    assert data["status"] == "optimal" and data["energy"] > 0 and data["duration"] > 0
    lengths = {len(data["trajectory"][n]) for n in ARRAYS}
    assert len(lengths) == 1 and lengths.pop() > 20
    with open(out_csv) as fh:
        rows = list(csv.reader(fh))
    assert set(ARRAYS) <= set(rows[0]) and len(rows) == len(data["trajectory"]["t"]) + 1
    assert out_png.stat().st_size > 10_000


def test_impossible_problem_exits_1_with_the_reason(capsys):
    code = main(["solve", str(ROOT / "problems" / "impossible_climb.toml")])
    out = capsys.readouterr().out
    assert code == 1
    assert "status: infeasible" in out and "start state breaks the limit of" in out


def test_solve_without_argument_runs_the_shipped_default(capsys):
    code = main(["solve", "--intervals", "20"])
    out = capsys.readouterr().out
    assert code == 0 and "gentle_climb" in out and "status: optimal" in out


BAD_FILES = [
    ("unknown-key", GOOD.replace("traction_margin = 0.9", "traction_margin = 0.9\nmax_sped = 3.0"),
     "limits.max_sped"),
    ("wrong-type", GOOD.replace("intervals = 20", 'intervals = "many"'), "solver.intervals"),
    ("out-of-range", GOOD.replace("traction_margin = 0.9", "traction_margin = 1.9"),
     "limits.traction_margin"),
    ("missing-field", GOOD.replace("yaw_deg = 90.0\n", ""), "start.yaw_deg"),
    ("missing-table", GOOD.replace("[soil]\npreset = \"dry_sand\"\n", ""), "[soil]"),
    ("bad-preset", GOOD.replace("tang2017", "tank"), "vehicle.preset"),
    ("not-toml", "[vehicle\n", "not valid TOML"),
]


@pytest.mark.parametrize("command", ["solve", "check"])
@pytest.mark.parametrize("text,key", [b[1:] for b in BAD_FILES], ids=[b[0] for b in BAD_FILES])
def test_bad_file_exits_2_with_one_line(tmp_path, capsys, command, text, key):
    code = main([command, _file(tmp_path, text)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and key in err and "Traceback" not in err


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nope.toml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_check_valid_file_exits_0_and_notes_hopeless(tmp_path, capsys):
    assert main(["check", _file(tmp_path, GOOD)]) == 0
    assert "valid problem" in capsys.readouterr().out
    assert main(["check", str(ROOT / "problems" / "impossible_climb.toml")]) == 0
    assert "infeasible before solving" in capsys.readouterr().out


@pytest.mark.parametrize("planner,line", [("lattice", "seed: lattice search"),
                                          ("rrtstar", "seed: OMPL rrtstar in")])
def test_seeded_solve_says_which_planner_seeded_it(tmp_path, capsys, planner, line):
    pytest.importorskip("ompl")
    text = GOOD.replace("[solver]", "[limits.corridor]\nx_min = -30.0\nx_max = 30.0\n"
                        "y_min = -10.0\ny_max = 50.0\n[solver]")
    text += f'[seed]\nplanner = "{planner}"\ntime = 0.5\n'
    out_png = tmp_path / "r.png"
    code = main(["solve", _file(tmp_path, text), "--plot", str(out_png)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "status: optimal" in out and line in out and "OMPL lattice" not in out
    assert out_png.stat().st_size > 10_000             # the plot draws the seed beside the optimum
