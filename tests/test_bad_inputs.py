"""The bad-input suite: every file in ``tests/bad_inputs/`` is a problem file (broken, hostile or
absurd) whose header comment says what trackopt must answer:

    # expect: exit 2, "start.yaw_deg = 1e+20 is out of range"
    # command: check            (optional; the default, which validates without solving)

One parametrised test runs each through the command line and checks the exit code, that the
expected text is in what the command printed (stderr for an error, which must be exactly one line
with no traceback), and nothing else. Adding a case is adding a file.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from trackopt.cli import main

CASES = Path(__file__).resolve().parent / "bad_inputs"
_EXPECT = re.compile(r'^#\s*expect:\s*exit\s+(\d+)\s*,\s*"(.*)"\s*$')
_COMMAND = re.compile(r"^#\s*command:\s*(\w+)")


def _header(path: Path):
    code = text = None
    command = "check"
    for line in path.read_bytes().decode("utf-8-sig").splitlines():
        if not line.startswith("#"):
            break
        m = _EXPECT.match(line)
        if m:
            code, text = int(m.group(1)), m.group(2)
        m = _COMMAND.match(line)
        if m:
            command = m.group(1)
    assert code is not None, f"{path.name}: no '# expect: exit N, \"...\"' line in its header"
    return command, code, text


FILES = sorted(CASES.glob("*.toml"))


def test_the_suite_is_there():
    assert len(FILES) >= 20


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_bad_input(path, capsys):
    command, code, text = _header(path)
    got = main([command, str(path)])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    if code == 2:
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1, cap.err
        assert lines[0].startswith(f"trackopt {command}: error: {path.name}: "), lines[0]
    assert got == code, cap.err or cap.out
    assert text in (cap.err if code else cap.out), cap.err or cap.out


def test_dem_with_absurd_elevations(tmp_path, capsys):
    """DEM samples of 1e300 m made every slope NaN ('start slope nan deg')."""
    np = pytest.importorskip("numpy")
    np.savez(tmp_path / "dem.npz", elevation=np.full((8, 8), 1e300), dx=30.0, dy=30.0)
    text = (CASES / "near_the_bounds.toml").read_text()
    head, rest = text.split("[terrain]")
    rest = rest[rest.index("[start]"):].replace("x = 0.0", "x = 60.0", 1)
    problem = tmp_path / "p.toml"
    problem.write_text(f'{head}[terrain]\ntype = "dem"\npath = "dem.npz"\n{rest}'
                       .replace("y = 0.0", "y = 60.0", 1))
    assert main(["check", str(problem)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "elevation = 1e+300 m is out of range" in err, err
