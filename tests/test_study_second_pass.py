"""Studies: the per-case account of the runner's rows (CPU, iterations of every stage, where the
warm start came from) and ``run.warm_mode = "second_pass"`` (every case from its default start,
then again from each solved grid neighbour, the better answer kept)."""

import json

import pytest

from trackopt.studies import run_study, study_from_dict
from _problems import STUDY_BASE, small_study
from trackopt.studies.runner import (COLUMNS, _chains, _keep_better, _neighbours,
                                     _second_pass_pairs, stage_record)

BASE = STUDY_BASE


def test_bad_warm_mode_is_named():
    with pytest.raises(ValueError, match="warm_mode"):
        small_study(warm_mode="sideways")


def test_grid_neighbours_are_one_value_away_along_one_key():
    st = small_study(warm_mode="second_pass")
    cases = st.cases()
    at = {(c.values["soil.preset"], c.values["terrain.slope_deg"]): c for c in cases}
    nbs = _neighbours(st, cases)
    got = {tuple(sorted((n.values["soil.preset"], n.values["terrain.slope_deg"])
                        for n in nbs[at["dry_sand", 6.0].case_id]))}
    assert got == {tuple(sorted([("dry_sand", 3.0), ("dry_sand", 9.0), ("sandy_loam", 6.0)]))}
    assert len(nbs[at["sandy_loam", 40.0].case_id]) == 2          # a corner: two neighbours
    # the first pass of a second-pass study: every case alone (no chain to wait for)
    assert all(len(ch) == 1 for ch in _chains(st, cases, 2))


def test_chains_longest_first():
    assert small_study().warm_mode == "second_pass"                     # the default
    st = study_from_dict({"name": "uneven", "problem": BASE,
                          "run": {"warm_start": True, "warm_mode": "chain"},
                          "list": {"soil.preset": ["dry_sand", "sandy_loam", "sandy_loam", "sandy_loam"],
                                   "terrain.slope_deg": [3.0, 3.0, 6.0, 9.0]},
                          })
    chains = _chains(st, st.cases(), 1)
    assert [len(ch) for ch in chains] == sorted((len(ch) for ch in chains), reverse=True)


def _payload(status, energy=None, cpu=1.0, its=10, guess=True):
    return dict(row=dict(status=status, energy=energy, duration=50.0 if energy else None,
                         message=status, cpu_time=cpu, compile_cpu=0.5, iterations_all=its,
                         stages="s"),
                guess={"t": [0.0]} if guess and status == "optimal" else None)


def test_second_pass_keeps_the_better_answer_and_counts_both_solves():
    st = small_study(warm_mode="second_pass")
    c, nb = st.cases()[:2]
    # a failed case solved from its neighbour: kept, said so, the cost of both
    won = _keep_better(_payload("failed"), _payload("optimal", 2e6, cpu=2.0, its=30), c, nb)
    assert won["row"]["status"] == "optimal" and won["row"]["warm_started"]
    assert "solved again from the solution of its neighbour" in won["row"]["message"]
    assert won["row"]["cpu_time"] == pytest.approx(3.0) and won["row"]["iterations_all"] == 40
    assert won["row"]["tried_from"] == [nb.case_id] and won["guess"]
    # a higher (or equal) objective, or a failure, leaves the first answer
    for attempt in (_payload("optimal", 3e6), _payload("optimal", 2e6 * (1 + 1e-7)), _payload("failed")):
        kept = _keep_better(_payload("optimal", 2e6), attempt, c, nb)
        assert kept["row"]["energy"] == 2e6 and kept["row"]["status"] == "optimal"
        assert kept["row"]["tried_from"] == [nb.case_id]
    lower = _keep_better(_payload("optimal", 2e6), _payload("optimal", 1.9e6), c, nb)
    assert lower["row"]["energy"] == 1.9e6 and "2e+06 -> 1.9e+06" in lower["row"]["message"]


def test_second_pass_pairs_skip_proven_cases_and_tried_neighbours():
    st = small_study(warm_mode="second_pass")
    cases = st.cases()
    at = {(c.values["soil.preset"], c.values["terrain.slope_deg"]): c for c in cases}
    done = {c.case_id: _payload("optimal", 1e6) for c in cases}
    done[at["dry_sand", 40.0].case_id] = _payload("infeasible")
    done[at["sandy_loam", 40.0].case_id] = _payload("infeasible")
    first = {k: d.get("guess") for k, d in done.items()}
    pairs = _second_pass_pairs(st, cases, done, first)
    assert all(c.values["terrain.slope_deg"] != 40.0 and nb.values["terrain.slope_deg"] != 40.0
               for c, nb in pairs)
    assert len(pairs) == 2 * (2 + 3 + 2)   # per soil: 3 deg (2 neighbours), 6 (3), 9 (2; not 40)
    c, nb = pairs[0]
    done[c.case_id]["row"]["tried_from"] = [nb.case_id]
    assert (c, nb) not in _second_pass_pairs(st, cases, done, first)
    assert _second_pass_pairs(small_study(warm_mode="chain"), cases, done, first) == []


@pytest.mark.slow
def test_second_pass_study_is_never_worse_than_its_first_pass_and_resumes(tmp_path):
    first = run_study(small_study(warm_start=False), tmp_path / "cold", serial=True, progress=False)
    rows = run_study(small_study(warm_mode="second_pass"), tmp_path / "sp", serial=True, progress=False)
    ref = {r["case_id"]: r for r in first}
    for r in rows:
        assert r["status"] == ref[r["case_id"]]["status"] or (
            ref[r["case_id"]]["status"] == "failed" and r["status"] == "optimal")
        if ref[r["case_id"]]["status"] == "optimal":
            assert r["energy"] <= ref[r["case_id"]]["energy"] * (1 + 1e-9)
        if r["status"] != "infeasible":
            assert r["cpu_time"] > 0 and r["iterations_all"] > 0 and r["stages"]
    assert set(COLUMNS) <= set(rows[0])
    # every pair tried is recorded: running again solves nothing
    stored = {p.name: p.read_text() for p in (tmp_path / "sp" / "cases").glob("*.json")}
    run_study(small_study(warm_mode="second_pass"), tmp_path / "sp", serial=True, progress=False)
    assert {p.name: p.read_text() for p in (tmp_path / "sp" / "cases").glob("*.json")} == stored


def test_stage_record_counts_every_stage():
    import trackopt
    from trackopt.io.problem_file import problem_from_dict

    r = trackopt.solve(problem_from_dict(dict(BASE)))
    its, text = stage_record(r)
    h = r.stats["homotopy"]
    assert text.startswith("time ") and "guided" in text
    final = (sum(a.iterations for a in r.refinements) if r.refinements
             else r.stats["iterations"])
    assert its == h["iterations"] + final
    json.dumps(text)


@pytest.mark.slow
def test_second_pass_on_dask_gives_the_serial_answers(tmp_path):
    serial = run_study(small_study(warm_mode="second_pass"), tmp_path / "s", serial=True, progress=False)
    dask = run_study(small_study(warm_mode="second_pass"), tmp_path / "d", workers=2, progress=False)
    ref = {r["case_id"]: r for r in serial}
    assert len(dask) == len(serial)
    for r in dask:
        s = ref[r["case_id"]]
        # (which neighbour's answer is kept may differ where two are within SECOND_PASS_GAIN)
        assert r["status"] == s["status"]
        if s["status"] == "optimal":
            assert r["energy"] == pytest.approx(s["energy"], rel=2e-5)
