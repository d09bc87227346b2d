"""Studies: expansion and validation of study files, Dask execution equal to one-by-one solves,
failures recorded as rows, and resuming an interrupted study."""

import json
import math

import pytest

import trackopt
from trackopt.studies import load_study, read_results, run_study, study_from_dict
from trackopt.studies.spec import case_hash

BASE = {
    "vehicle": {"preset": "tang2017"}, "soil": {"preset": "dry_sand"},
    "terrain": {"type": "plane", "slope_deg": 5.0},
    "start": {"x": 0.0, "y": 0.0, "yaw_deg": 90.0, "speed": 1.0}, "goal": {"x": 0.0, "y": 40.0},
    "objective": {"type": "energy"}, "solver": {"intervals": 16},
}
# 2 soils x 4 slopes = 8 cases; 40 deg is steeper than dry sand can carry anywhere (infeasible)
GRID = {"soil.preset": ["dry_sand", "sandy_loam"], "terrain.slope_deg": [3.0, 6.0, 9.0, 40.0]}


def small_study(**run):
    return study_from_dict({"name": "small", "problem": BASE, "grid": GRID, "run": run})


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
    ({"problem": BASE, "grids": {}}, "unknown key(s) grids"),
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
    rows = run_study(small_study(warm_start=True), tmp_path, serial=True, progress=False)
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
    st = study_from_dict({"problem": BASE, "grid": {"terrain.slope_deg": [2.0, 4.0, 6.0, 8.0]}})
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
    base.write_text("""
[vehicle]
preset = "tang2017"
[soil]
preset = "dry_sand"
[terrain]
type = "plane"
slope_deg = 5.0
[start]
x = 0.0
y = 0.0
yaw_deg = 90.0
speed = 1.0
[goal]
x = 0.0
y = 30.0
[solver]
intervals = 12
""")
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
