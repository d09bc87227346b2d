"""Progress on stderr: stages and IPOPT's iterations when a reporter is on, nothing when silent
(the library default) or with --quiet, and never on stdout."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import trackopt
from trackopt import progress
from trackopt.cli import main
from trackopt.solvers import _seed

ROOT = Path(__file__).resolve().parents[1]
QUICK = ["--intervals", "8"]


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _gentle():
    return trackopt.load_problem(ROOT / "problems" / "gentle_climb.toml").with_options(intervals=8)


def test_a_reporter_shows_the_solve_stage_and_ipopt_iterations():
    buf = io.StringIO()
    with progress.reporting(progress.Reporter(buf)):
        r = trackopt.solve(_gentle())
    text = buf.getvalue()
    assert r.status == "optimal"
    assert "] solve: IPOPT on" in text
    assert "objective" in text and "constraint violation" in text
    assert f"Solve_Succeeded after {r.stats['iterations']} iterations, objective" in text


def test_seed_planning_is_a_stage():
    buf = io.StringIO()

    def no_path(problem, planner):
        raise RuntimeError("no path")

    with progress.reporting(progress.Reporter(buf)):
        guess, why, _ = _seed(no_path, _gentle(), "lattice")
    assert guess is None and "no path" in why
    assert "seed planning: the lattice" in buf.getvalue()


def test_silent_by_default_and_the_context_is_restored():
    assert not progress.current().enabled
    assert progress.ipopt_options(3, [0.0], [1.0]) == {}
    with progress.reporting(progress.Reporter(io.StringIO())) as rep:
        assert progress.current() is rep
    assert not progress.current().enabled
    assert not progress.for_terminal(stream=io.StringIO()).enabled       # not a terminal
    assert not progress.for_terminal(quiet=True, stream=_Terminal()).enabled
    assert progress.for_terminal(stream=_Terminal()).enabled


def test_cli_shows_progress_on_a_terminal_and_quiet_silences_it(monkeypatch, capsys):
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["solve", *QUICK]) == 0
    assert "] solve: IPOPT on" in err.getvalue() and "constraint violation" in err.getvalue()
    assert "constraint violation" not in capsys.readouterr().out

    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["solve", *QUICK, "--quiet"]) == 0
    assert err.getvalue() == ""


def test_json_to_stdout_holds_no_progress(monkeypatch, capsys):
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["solve", *QUICK, "--json", "-"]) == 0
    out = capsys.readouterr().out
    assert "constraint violation" not in out and "IPOPT on" not in out
    # the JSON document is whole (the summary lines before it move to stderr with the CLI's
    # --json - convention; progress never touches stdout)
    doc = json.loads(out if out.lstrip().startswith("{") else out[out.index("\n{") + 1:])
    assert doc["status"] == "optimal"
    assert "] solve" in err.getvalue()
