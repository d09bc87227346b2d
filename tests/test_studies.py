"""Studies: expansion and validation of study files, Dask execution equal to one-by-one solves,
failures recorded as rows, and resuming an interrupted study."""

import json
import math

import pytest

import trackopt
from trackopt.studies import load_study, read_results, run_study, study_from_dict
from _problems import STUDY_BASE, STUDY_GRID, plane_climb, small_study
from trackopt.studies.spec import case_hash

BASE, GRID = STUDY_BASE, STUDY_GRID


def test_grid_expansion_and_stable_ids():
    st = small_study()
    cases = st.cases()
    assert len(cases) == 8 and len({c.case_id for c in cases}) == 8
    assert cases[0].spec["soil"]["preset"] == "dry_sand" and cases[0].spec["terrain"]["slope_deg"] == 3.0
    assert BASE["terrain"]["slope_deg"] == 5.0, "the base spec is not modified"
    assert cases[0].case_id == case_hash(cases[0].spec) == small_study().cases()[0].case_id


def test_list_and_sample():
    st = study_from_dict({"problem": BASE, "list": {"terrain.slope_deg": [1, 2], "goal.y": [30.0, 50.0]},
                          "sample": {"n": 3, "rng_seed": 7, "limits.traction_margin": [0.5, 0.9],
                                     "objective.type": {"choices": ["energy", "time"]}}})
    cases = st.cases()
    assert len(cases) == 6
    assert {c.values["goal.y"] for c in cases} == {30.0, 50.0}
    assert all(0.5 <= c.values["limits.traction_margin"] <= 0.9 for c in cases)
    again = study_from_dict({"problem": BASE, "list": {"terrain.slope_deg": [1, 2], "goal.y": [30.0, 50.0]},
                             "sample": {"n": 3, "rng_seed": 7, "limits.traction_margin": [0.5, 0.9],
                                        "objective.type": {"choices": ["energy", "time"]}}}).cases()
    assert [c.case_id for c in again] == [c.case_id for c in cases]   # seeded


@pytest.mark.parametrize("spec,needle", [
    ({"problem": BASE, "grid": {"soil.preset": "dry_sand"}}, "non-empty array"),
    ({"problem": BASE, "grid": {"slope": [1, 2]}}, "dotted path"),
    ({"problem": BASE, "grids": {}}, "study.grids: unknown key"),
    ({"grid": GRID}, "base problem"),
    ({"problem": BASE, "list": {"goal.y": [1, 2], "goal.x": [1]}}, "equal lengths"),
    ({"problem": BASE, "sample": {"n": 0}}, "sample.n"),
    ({"problem": BASE, "sample": {"n": 2, "goal.y": [5, 1]}}, "low <= high"),
    ({"problem": BASE, "run": {"warm_start": "yes"}}, "warm_start"),
    ({"problem": BASE, "grid": GRID, "run": {"continuation": "goal.y"}}, "not a varied key"),
])
def test_bad_study_files_name_the_key(spec, needle):
    with pytest.raises(ValueError, match=None) as exc:
        study_from_dict(spec)
    assert needle in str(exc.value)


def test_bad_case_value_is_reported_with_its_case():
    st = study_from_dict({"problem": BASE, "grid": {"terrain.slope_deg": [5.0, 95.0]}})
    with pytest.raises(ValueError, match=r"case 1 \(terrain.slope_deg = 95.0\).*slope_deg"):
        st.validate_cases()


def one_by_one(study):
    out = {}
    for c in study.cases():
        r = trackopt.solve(trackopt.io.problem_file.problem_from_dict(c.spec))
        out[c.case_id] = r
    return out


@pytest.fixture(scope="module")
def reference():
    import trackopt.io.problem_file  # noqa: F401
    return one_by_one(small_study(warm_start=False))


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_numbers_as_one_by_one(tmp_path, reference):
    st = small_study(warm_start=False)
    rows = run_study(st, tmp_path, workers=2, progress=False)
    assert len(rows) == 8
    for row in rows:
        ref = reference[row["case_id"]]
        assert row["status"] == ref.status
        if ref.status == "optimal":
            assert row["energy"] == pytest.approx(ref.energy, rel=1e-9)
            assert row["duration"] == pytest.approx(ref.duration, rel=1e-9)
    statuses = {r["terrain.slope_deg"]: r["status"] for r in rows}
    assert statuses[40.0] == "infeasible" and statuses[3.0] == "optimal"
    table = read_results(tmp_path)
    assert len(table) == 8 and set(table[0]) >= {"soil.preset", "terrain.slope_deg", "status", "energy"}


@pytest.mark.slow
def test_warm_started_study_matches_cold_solves(tmp_path, reference):
    rows = run_study(small_study(warm_start=True, warm_mode="chain"), tmp_path, serial=True,
                     progress=False)
    assert any(r["warm_started"] for r in rows)
    for row in rows:
        ref = reference[row["case_id"]]
        assert row["status"] == ref.status
        if ref.status == "optimal":
            # a warm start may land on a slightly better point of this nearly flat optimum (the
            # energy of a constant-heading climb hardly depends on the speed profile, docs/optimal-control.md):
            # measured 2e-4 lower at most; never worse than the cold solve beyond tolerance
            assert ref.energy * (1 - 2e-3) <= row["energy"] <= ref.energy * (1 + 1e-5)


def test_a_case_that_raises_is_recorded_and_the_rest_complete(tmp_path, monkeypatch):
    import trackopt.pipeline

    real = trackopt.pipeline.solve

    def flaky(problem, **kw):
        if problem.soil.name == "sandy_loam" and abs(problem.terrain.slope_angle - math.radians(6)) < 1e-9:
            raise RuntimeError("simulated crash in the solver")
        return real(problem, **kw)

    monkeypatch.setattr(trackopt.pipeline, "solve", flaky)
    st = study_from_dict({"problem": BASE, "grid": {"soil.preset": ["sandy_loam"],
                                                    "terrain.slope_deg": [3.0, 6.0, 40.0]},
                          "run": {"warm_start": False}})
    rows = {r["terrain.slope_deg"]: r for r in run_study(st, tmp_path, serial=True, progress=False)}
    assert rows[6.0]["status"] == "error" and "simulated crash" in rows[6.0]["message"]
    assert rows[40.0]["status"] == "infeasible" and rows[40.0]["message"]
    assert rows[3.0]["status"] == "optimal"


def test_an_interrupted_study_resumes_without_resolving(tmp_path, monkeypatch):
    st = study_from_dict({"problem": BASE, "grid": {"terrain.slope_deg": [2.0, 4.0, 6.0, 8.0]},
                          "run": {"warm_mode": "chain"}})   # (second_pass: test_study_second_pass)
    first = run_study(st, tmp_path, serial=True, progress=False, max_cases=2)
    assert len(first) == 2
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "cases").glob("*.json")}
    calls = []
    import trackopt.pipeline

    real = trackopt.pipeline.solve

    def counting(problem, **kw):
        calls.append(problem.terrain.slope_angle)
        return real(problem, **kw)

    monkeypatch.setattr(trackopt.pipeline, "solve", counting)
    rows = run_study(st, tmp_path, serial=True, progress=False)
    assert len(rows) == 4 and all(r["status"] == "optimal" for r in rows)
    solved = sorted(round(math.degrees(a), 6) for a in calls)
    assert solved[0] == 6.0 and set(solved) == {6.0, 8.0}   # (a warm-start retry may solve twice)
    for p in (tmp_path / "cases").glob("*.json"):
        if p.name in stamps:
            assert p.stat().st_mtime_ns == stamps[p.name], "a finished case was solved again"
    # a half-written case file (interrupted write) is solved again
    victim = next(iter(stamps))
    (tmp_path / "cases" / victim).write_text("{not json")
    calls.clear()
    run_study(st, tmp_path, serial=True, progress=False)
    assert len(calls) >= 1
    assert json.loads((tmp_path / "cases" / victim).read_text())["row"]["status"] == "optimal"


def test_study_file_with_base_problem_and_cli(tmp_path, capsys):
    from trackopt.cli import main
    base = tmp_path / "base.toml"
    base.write_text(plane_climb(slope_deg=5.0, goal_y=30.0, goal_speed=None, objective=None,
                                limits=False, intervals=12))
    study = tmp_path / "s.toml"
    study.write_text('base = "base.toml"\n[grid]\n"terrain.slope_deg" = [2.0, 40.0]\n')
    assert load_study(study).cases()[1].spec["terrain"]["slope_deg"] == 40.0
    out = tmp_path / "out"
    assert main(["sweep", str(study), "--out", str(out), "--serial", "--no-progress"]) == 0
    assert "2 cases" in capsys.readouterr().out
    png = tmp_path / "r.png"
    assert main(["report", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "infeasible" in text and png.stat().st_size > 10_000
    assert main(["sweep", str(tmp_path / "nope.toml"), "--out", str(out)]) == 2
    assert "not found" in capsys.readouterr().err


# -- the study made meaningful: holdable start headings, warm starts, panels that fit ----------

def _switchback_study(**run):
    base = dict(BASE, start={"x": 0.0, "y": 0.0, "yaw_deg": 152.0, "speed": 1.0},
                goal={"x": 0.0, "y": 60.0}, limits={"traction_margin": 0.8, "max_speed": 1.0})
    return study_from_dict({"problem": base, "grid": {"soil.preset": ["dry_sand", "clay"],
                                                      "terrain.slope_deg": [20.0, 30.0]},
                            "run": run})


def test_holdable_start_heading_moves_only_the_starts_that_cannot_be_held():
    from trackopt.io.problem_file import problem_from_dict
    from trackopt.solvers.feasibility import check_state

    fixed = {(c.values["soil.preset"], c.values["terrain.slope_deg"]): c
             for c in _switchback_study().cases()}
    held = {(c.values["soil.preset"], c.values["terrain.slope_deg"]): c
            for c in _switchback_study(start_heading="holdable").cases()}
    # dry sand at 20 deg holds the base's heading: unchanged, same case id
    assert held["dry_sand", 20.0].case_id == fixed["dry_sand", 20.0].case_id
    assert held["dry_sand", 20.0].note == ""
    # dry sand at 30 and clay at 20 cannot: moved to a heading that can, and noted
    for key in (("dry_sand", 30.0), ("clay", 20.0)):
        c = held[key]
        assert "cannot be held" in c.note and c.case_id != fixed[key].case_id
        p = problem_from_dict(c.spec)
        st = p.start
        assert check_state(p, "start", st.x, st.y, st.yaw, st.speed) is None
        assert check_state(problem_from_dict(fixed[key].spec), "start", st.x, st.y,
                           math.radians(152.0), st.speed) is not None
    # clay at 30 deg holds no heading at all: left as it is (answered infeasible, proven)
    assert held["clay", 30.0].note == "" and held["clay", 30.0].case_id == fixed["clay", 30.0].case_id
    with pytest.raises(ValueError, match="start_heading"):
        _switchback_study(start_heading="free")


def test_chains_split_only_to_one_per_worker_and_failed_cases_are_retried_from_a_neighbour():
    from trackopt.studies.runner import _chains, _merge_retry, _retries

    st = small_study(warm_start=True, warm_mode="chain")
    cases = st.cases()
    assert len(_chains(st, cases, 2)) == 2            # two soils, two workers: no extra cold start
    assert len(_chains(st, cases, 3)) == 3
    dry = sorted((c for c in cases if c.values["soil.preset"] == "dry_sand"),
                 key=lambda c: c.values["terrain.slope_deg"])

    def row(status, warm_tried=False):
        return dict(row=dict(status=status, message=status, warm_tried=warm_tried),
                    guess={"t": [0.0]} if status == "optimal" else None)

    done = {c.case_id: row("optimal") for c in cases}
    done[dry[0].case_id] = row("failed")                      # the first: cold, then failed
    done[dry[2].case_id] = row("failed", warm_tried=True)     # warm from 6 deg, still failed
    done[dry[3].case_id] = row("infeasible")                  # proven: never retried
    pairs = {c.case_id: nb.case_id for c, nb in _retries(st, cases, done)}
    assert pairs == {dry[0].case_id: dry[1].case_id}
    # 9 deg: its upper neighbour (40 deg) has no solution, its lower one was tried
    kept = _merge_retry(done[dry[0].case_id], row("failed"), dry[1])
    assert kept["row"]["status"] == "failed" and "failed too" in kept["row"]["message"]
    assert kept["row"]["retried"]
    won = _merge_retry(done[dry[0].case_id], row("optimal"), dry[1])
    assert won["row"]["status"] == "optimal" and "solved again" in won["row"]["message"]
    done[dry[0].case_id] = kept
    assert _retries(st, cases, done) == []                    # once only


def _rows(objectives=("energy",)):
    rows = []
    for obj in objectives:
        for soil in ("dry_sand", "clay"):
            for s, status in ((10.0, "optimal"), (20.0, "optimal"), (30.0, "infeasible")):
                r = {"soil.preset": soil, "terrain.slope_deg": s, "status": status,
                     "energy": 1e6 * s if status == "optimal" else None,
                     "duration": 100.0 if status == "optimal" else None}
                if len(objectives) > 1:
                    r["objective.type"] = obj
                rows.append(r)
    return rows


def test_report_panels_fit_the_objective(tmp_path):
    from trackopt.studies.report import plot_study, study_title

    varied = ["soil.preset", "terrain.slope_deg"]
    fig = plot_study(_rows(), varied, objective="energy")
    assert len(fig.axes) == 2                                  # no time-vs-energy panel
    ax = fig.axes[0]
    assert ax.get_ylabel() == "energy (kJ)" and not ax.lines[0].get_xydata().size == 0
    labels = ax.get_legend_handles_labels()[1]
    assert "infeasible (proven before solving)" in labels      # the marks are explained
    assert not [ln for ln in ax.lines if ln.get_linestyle() == "-" and len(ln.get_xdata()) == 2
                and ln.get_xdata()[0] == ln.get_xdata()[1]]    # no vertical lines
    assert len(plot_study(_rows(("energy", "time")), varied + ["objective.type"]).axes) == 3
    fig = plot_study(_rows(), varied, objective="time")
    assert fig.axes[0].get_ylabel() == "duration (s)"
    # the title: the study's name and description, not the folder
    (tmp_path / "study.json").write_text(json.dumps({"name": "switchback_soils",
                                                     "description": "energy vs slope",
                                                     "objective": "energy"}))
    assert study_title(tmp_path) == ("switchback_soils: energy vs slope", "energy")
    assert study_title(tmp_path / "nope")[0] == "nope"


def test_the_shipped_study_starts_every_case_it_can_at_a_holdable_heading():
    from pathlib import Path

    from trackopt.io.problem_file import problem_from_dict
    from trackopt.solvers.feasibility import hopeless

    st = load_study(Path(__file__).resolve().parents[1] / "problems" / "study_switchback_soils.toml")
    assert st.description and st.start_heading == "holdable" and st.warm_start
    refused = {(c.values["soil.preset"], c.values["terrain.slope_deg"])
               for c in st.validate_cases() if hopeless(problem_from_dict(c.spec, base_dir=st.base_dir))}
    # clay holds no climbing heading at 20 deg and no heading at all at 25 and 30: proven
    assert refused == {("clay", 20.0), ("clay", 25.0), ("clay", 30.0)}
