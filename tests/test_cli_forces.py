"""``trackopt forces`` and ``trackopt presets``: tables, JSON, plots and one-line input errors."""

import json
import subprocess
import sys

import pytest

from trackopt.cli import main


def run_cli(*args):
    """Run the installed entry point in a subprocess, as a user would."""
    return subprocess.run([sys.executable, "-m", "trackopt", *args], capture_output=True, text=True,
                          timeout=120)


def test_forces_default_prints_a_table(capsys):
    assert main(["forces", "--steps", "5"]) == 0
    out = capsys.readouterr().out
    assert "F_L kN" in out and "Fmax_L" in out and "points within every traversability limit" in out
    assert "nan" not in out.lower()


@pytest.mark.parametrize("sweep,rng", [("heading", ["0", "360"]), ("radius", ["-2", "-200"]),
                                       ("speed", ["0", "8"])])
def test_forces_sweeps_write_json_and_plot(tmp_path, sweep, rng, capsys):
    js, png = tmp_path / "f.json", tmp_path / "f.png"
    code = main(["forces", "--vehicle", "tang2017", "--soil", "sandy_loam", "--sweep", sweep,
                 "--range", *rng, "--steps", "7", "--json", str(js), "--plot", str(png)])
    assert code == 0
    data = json.loads(js.read_text())
    assert len(data["values"]) == 7 and len(data["result"]["F_left"]) == 7
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_forces_json_to_stdout_is_valid_json():
    p = run_cli("forces", "--steps", "3", "--json", "-")
    assert p.returncode == 0
    text = p.stdout[p.stdout.index("{"):]
    assert json.loads(text)["sweep"] == "heading"


@pytest.mark.parametrize("args,needle", [
    (["--slope-deg", "95"], "--slope-deg"), (["--speed", "-1"], "--speed"),
    (["--radius", "0"], "--radius"), (["--vehicle", "tank"], "--vehicle: unknown vehicle preset 'tank'"),
    (["--soil", "dry_snad"], "did you mean dry_sand"), (["--steps", "1"], "--steps"),
    (["--sweep", "radius", "--range", "-2", "5"], "--range"),
    # absurd but finite flags printed NaN tables or 300-digit forces with exit code 0
    (["--heading-deg", "inf", "--sweep", "speed"], "--heading-deg = inf is not finite"),
    (["--heading-deg", "1e300", "--sweep", "speed"], "--heading-deg = 1e+300 is out of range"),
    (["--accel", "1e300"], "--accel = 1e+300 is out of range; accepted range [-100, 100] m/s^2"),
    (["--speed", "1e300"], "--speed = 1e+300 is out of range; accepted range [0, 100] m/s"),
    (["--radius", "1e-300"], "--radius = 1e-300 is out of range; accepted: |R| >= 0.01 m"),
    (["--sweep", "radius", "--range", "10", "inf"], "a radius sweep needs finite radii"),
    (["--sweep", "heading", "--range", "nan", "5"], "--range = nan is not finite"),
    (["--sweep", "heading", "--range", "0", "1e300"], "--range = 1e+300 is out of range"),
    (["--sweep", "speed", "--range", "0", "1e300"], "--range = 1e+300 is out of range"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle):
    p = run_cli("forces", *args)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0]


@pytest.mark.parametrize("args", [["--heading-deg", "720", "--sweep", "speed"], ["--accel", "-100"],
                                  ["--speed", "100"], ["--radius", "-0.01"], ["--radius", "inf"],
                                  ["--sweep", "heading", "--range", "-720", "720"]])
def test_flags_at_their_bounds_print_finite_tables(args, capsys):
    assert main(["forces", "--steps", "5", *args]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and max(len(line) for line in out.splitlines()) < 200


def test_presets_lists_every_preset_with_source(capsys):
    import trackopt
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    for name in list(trackopt.vehicles) + list(trackopt.soils):
        assert f"\n{name}\n" in out
    assert out.count("source: ") == len(trackopt.vehicles) + len(trackopt.soils)


def test_presets_json(tmp_path):
    f = tmp_path / "p.json"
    assert main(["presets", "soils", "--json", str(f)]) == 0
    data = json.loads(f.read_text())
    assert data["soils"]["dry_sand"]["values"]["cohesion"] == 1040.0
    assert data["soils"]["dry_sand"]["units"]["cohesion"] == "Pa"
