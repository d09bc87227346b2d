"""Command-line conventions shared by every command: ``--json -`` writes only JSON to stdout,
``--plot`` names without an extension get ``.png`` (and the command says so), output folders are
checked before the work, odd input files (a folder, a byte-order mark, a study file, a text file
named .npz, a missing DEM, nesting past the parser's limit) give one line and exit 2, and a
closed pipe (``trackopt turn | head -3``) ends the command quietly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from _problems import plane_climb
from trackopt.cli import main

ROOT = Path(__file__).resolve().parents[1]
GOOD = plane_climb()


def _file(tmp_path, text, name="p.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def _dem_problem(tmp_path, dem_name):
    head, rest = GOOD.split("[terrain]")
    rest = rest[rest.index("[start]"):]
    return _file(tmp_path, f'{head}[terrain]\ntype = "dem"\npath = "{tmp_path / dem_name}"\n{rest}')


def _one_line_error(capsys, code, *words):
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, err
    return err


# --json - ---------------------------------------------------------------------------------------

def test_solve_json_to_stdout_is_only_json(tmp_path, capsys):
    code = main(["solve", _file(tmp_path, GOOD), "--json", "-"])
    cap = capsys.readouterr()
    assert code == 0
    data = json.loads(cap.out)                      # nothing but the JSON document on stdout
    assert data["status"] == "optimal"
    assert "status: optimal" in cap.err and "energy:" in cap.err


@pytest.mark.parametrize("argv", [["forces", "--steps", "3"], ["presets"],
                                  ["turn", "--speed", "5"]], ids=["forces", "presets", "turn"])
def test_every_json_dash_is_only_json(capsys, argv):
    main(argv + ["--json", "-"])
    json.loads(capsys.readouterr().out)


# --plot names and output folders -----------------------------------------------------------------

def test_plot_without_extension_writes_png_and_says_so(tmp_path, capsys):
    target = tmp_path / "figs"
    assert main(["forces", "--steps", "3", "--plot", str(target)]) == 0
    assert (tmp_path / "figs.png").is_file()
    assert f"plot written to {target}.png" in capsys.readouterr().out


def test_plot_given_a_folder_writes_folder_png_and_says_so(tmp_path, capsys):
    folder = tmp_path / "out"
    folder.mkdir()
    assert main(["forces", "--steps", "3", "--plot", str(folder)]) == 0
    assert (tmp_path / "out.png").is_file()
    assert f"plot written to {folder}.png" in capsys.readouterr().out


@pytest.mark.parametrize("flag,name,words", [
    ("--plot", "r.txt", ["unknown image format", ".png"]),
    ("--plot", "missing/r.png", ["does not exist"]),
    ("--json", "missing/r.json", ["--json", "does not exist"]),
    ("--csv", "missing/r.csv", ["--csv", "does not exist"]),
])
def test_bad_output_path_is_refused_before_solving(tmp_path, capsys, flag, name, words):
    code = main(["solve", _file(tmp_path, GOOD), flag, str(tmp_path / name)])
    _one_line_error(capsys, code, *words)


# odd input files ----------------------------------------------------------------------------------

@pytest.mark.parametrize("command", ["solve", "check"])
def test_folder_as_problem_file(tmp_path, capsys, command):
    _one_line_error(capsys, main([command, str(tmp_path)]), "is a folder")


def test_utf8_byte_order_mark_is_accepted(tmp_path, capsys):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    assert main(["check", str(f)]) == 0
    assert "valid problem" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["solve", "check"])
def test_study_file_given_to_a_problem_command_points_to_sweep(tmp_path, capsys, command):
    _file(tmp_path, GOOD, "base.toml")
    study = _file(tmp_path, 'name = "s"\nbase = "base.toml"\n[grid]\n"terrain.slope_deg" = [5.0]\n',
                  "study.toml")
    _one_line_error(capsys, main([command, study]), "study file", "trackopt sweep")


def test_shipped_study_given_to_solve_points_to_sweep(capsys):
    code = main(["solve", str(ROOT / "problems" / "study_switchback_soils.toml")])
    _one_line_error(capsys, code, "study file", "trackopt sweep")


@pytest.mark.parametrize("kind", ["text", "empty", "npy", "dx-array"])
def test_bad_npz_dem_gives_one_line(tmp_path, capsys, kind):
    dem = tmp_path / "grid.npz"
    if kind == "text":
        dem.write_text("elevation = 1 2 3\n")
    elif kind == "empty":
        dem.write_bytes(b"")
    elif kind == "npy":
        with open(dem, "wb") as fh:
            np.save(fh, np.zeros((5, 5)))
    else:
        np.savez(dem, elevation=np.zeros((5, 5)), dx=np.array([1.0, 2.0]), dy=1.0)
        dem = Path(str(dem))
    words = {"text": ["not a NumPy .npz archive"], "empty": ["not a NumPy .npz archive"],
             "npy": ["a .npy array"], "dx-array": ["'dx'", "one number"]}[kind]
    code = main(["check", _dem_problem(tmp_path, "grid.npz")])
    _one_line_error(capsys, code, "p.toml: terrain.path", *words)


def test_missing_dem_names_the_problem_file(tmp_path, capsys):
    code = main(["check", _dem_problem(tmp_path, "nowhere.npz")])
    err = _one_line_error(capsys, code, "no such file")
    assert err.startswith("trackopt check: error: p.toml: terrain.path")


@pytest.mark.parametrize("text", ["x = " + "[" * 3000 + "]" * 3000,
                                  "x = " + "{a = " * 3000 + "1" + "}" * 3000],
                         ids=["arrays", "inline-tables"])
def test_deep_nesting_gives_one_line(tmp_path, capsys, text):
    code = main(["check", _file(tmp_path, text + "\n")])
    _one_line_error(capsys, code, "nested too deeply")


# a closed pipe --------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [["turn"], ["presets"], ["--help"]])
def test_closed_pipe_ends_quietly(argv):
    """As ``trackopt turn | head -3`` once the reader has gone: no traceback, exit 0."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               MPLBACKEND="Agg")
    try:
        proc = subprocess.run([sys.executable, "-m", "trackopt", *argv], stdout=write_end,
                              stderr=subprocess.PIPE, env=env, timeout=120)
    finally:
        os.close(write_end)
    assert proc.returncode == 0
    assert proc.stderr.decode().strip() == ""


# the JSON of a transient result --------------------------------------------------------------------

def test_transient_result_json_is_valid(tmp_path, capsys):
    """A transient solve (stopped after 5 iterations, so quick) writes plain JSON: its stats once
    held a nested Result (the quasi-steady warm start) that ``json`` could not encode."""
    text = (ROOT / "problems" / "transient_turn_firm.toml").read_text()
    text = text.replace("[solver]", "[solver]\nmax_iter = 5", 1)
    code = main(["solve", _file(tmp_path, text, "transient.toml"), "--intervals", "6", "--json", "-"])
    cap = capsys.readouterr()
    assert code == 1 and "status: failed" in cap.err
    data = json.loads(cap.out)
    assert data["status"] == "failed" and len(data["trajectory"]["t"]) > 6


def test_problem_file_given_to_sweep_points_to_solve(tmp_path, capsys):
    code = main(["sweep", _file(tmp_path, GOOD), "--out", str(tmp_path / "out"), "--serial"])
    _one_line_error(capsys, code, "this is a problem file", "trackopt solve")


def test_a_keyerror_inside_trackopt_is_not_bad_input(monkeypatch, capsys):
    """KeyError(None) from the status text of a NaN iterate printed 'trackopt solve: error: None'
    with exit code 2, as if the input were wrong; a preset name's KeyError still is bad input."""
    import trackopt.cli.presets as presets

    def broken(args):
        return {}[None]

    monkeypatch.setattr(presets, "run", broken)
    with pytest.raises(KeyError):
        main(["presets"])
    assert main(["forces", "--vehicle", "tank"]) == 2
    assert "unknown vehicle preset 'tank'" in capsys.readouterr().err


def test_map_speed_is_bounded(tmp_path, capsys):
    """--speed 1e300 drew a map at 1e+300 m/s (exit 0)."""
    _one_line_error(capsys, main(["map", _file(tmp_path, GOOD), "--speed", "1e300"]),
                    "--speed = 1e+300 is out of range; accepted range (0, 100] m/s")


def test_report_of_a_foreign_csv_names_the_missing_columns(tmp_path, capsys):
    """A results.csv not written by sweep said only 'trackopt report: error: status'."""
    (tmp_path / "results.csv").write_text("a,b\n1,2\n")
    _one_line_error(capsys, main(["report", str(tmp_path)]),
                    "results.csv has no status, energy, duration column(s)")


def test_sweep_with_an_unreachable_scheduler_is_one_line(tmp_path):
    """Dask's connection timeout was a traceback with exit code 1."""
    study = tmp_path / "s.toml"
    (tmp_path / "base.toml").write_text(GOOD)
    study.write_text('name = "s"\nbase = "base.toml"\n[grid]\n"terrain.slope_deg" = [5.0]\n')
    env = dict(os.environ, DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="1s")
    p = subprocess.run([sys.executable, "-m", "trackopt", "sweep", str(study), "--out",
                        str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:1", "--no-progress"],
                       capture_output=True, text=True, timeout=120, env=env)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert lines[0].startswith("trackopt sweep: error: --scheduler tcp://127.0.0.1:1: Timed out")


def test_every_long_command_takes_quiet(tmp_path, capsys):
    """solve, map and sweep took --quiet; drive refused it ('unrecognized arguments')."""
    problem = _file(tmp_path, GOOD + '\n[path]\npoints = [[0.0, 0.0], [0.0, 100.0]]\n')
    assert main(["drive", problem, "--quiet"]) in (0, 1)
    assert "unrecognized" not in capsys.readouterr().err
