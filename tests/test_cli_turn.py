"""``trackopt turn``: output, JSON, plot to a file, exit codes."""

import json

import pytest

from trackopt.cli import main


def test_turn_prints_radius_slips_forces_and_powers(capsys):
    assert main(["turn", "--speed", "10", "--speed-difference-ratio", "0.05",
                 "--pressure", "uniform"]) == 0
    out = capsys.readouterr().out
    assert "status: ok" in out and "radius" in out and "under-steer parameter" in out
    for word in ("slip", "Fx kN", "P kW", "left", "right", "total sprocket power"):
        assert word in out


def test_turn_json_to_stdout_and_steering_ratio(capsys):
    assert main(["turn", "--vehicle", "apc", "--soil", "new_ground_clay", "--speed", "7",
                 "--steering-ratio", "1.26", "--json", "-"]) == 0
    text = capsys.readouterr().out
    data = json.loads(text[text.index("{"):])
    r = data["result"]
    assert r["status"] == "ok" and r["steering_ratio"] == pytest.approx(1.26)
    assert r["radius"] > 0 and r["outputs"]["W_right"] > r["outputs"]["W_left"]


def test_turn_json_is_strict_json(tmp_path, capsys):
    """The continuation history starts straight (radius inf): json.dumps wrote 'Infinity', which
    strict parsers refuse; non-finite numbers are null, as in Result.to_json."""
    path = tmp_path / "turn.json"
    assert main(["turn", "--speed-difference-ratio", "0.1", "--json", str(path)]) == 0
    text = path.read_text()
    assert "Infinity" not in text and "NaN" not in text
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert data["result"]["path"]["radius"][0] is None


def test_turn_plot_is_written(tmp_path, capsys):
    path = tmp_path / "turn.png"
    assert main(["turn", "--steering-ratio", "1.1", "--plot", str(path)]) == 0
    assert path.stat().st_size > 10_000
    assert f"plot written to {path}" in capsys.readouterr().out


def test_failed_turn_exits_1(capsys):
    assert main(["turn", "--speed", "19", "--speed-difference-ratio", "0.4"]) == 1
    assert "status: failed" in capsys.readouterr().out


@pytest.mark.parametrize("argv,msg", [
    (["--speed", "-1"], "speed = -1 is out of range"),
    (["--slope-deg", "95"], "--slope-deg = 95 is out of range"),
    (["--pressure", "dual:9"], "DualTrapezoid.k = 9"),
    (["--vehicle", "tang"], "--vehicle: unknown vehicle preset"),
    (["--soil", "dry_snad"], "--soil: unknown soil preset 'dry_snad'; did you mean dry_sand"),
    (["--steering-ratio", "0"], "steering_ratio = 0 is out of range"),
    # 1e300 m/s printed a failed turn with NaN forces and exit code 1
    (["--speed", "1e300"], "--speed = 1e+300 is out of range; accepted range (0, 100] m/s"),
    (["--heading-deg", "1e300"], "--heading-deg = 1e+300 is out of range; accepted range [-720, 720] deg"),
])
def test_bad_input_is_one_line_and_exit_2(argv, msg, capsys):
    assert main(["turn", *argv]) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
