"""Study files: a base problem and what to vary, validated like problem files.

```toml
name = "switchback_soils"
base = "steep_climb_switchback.toml"    # a problem file, relative to this file (or inline [problem])
[problem]                               # optional: problem tables merged over the base
solver = { intervals = 60 }
[grid]                                  # every combination (cartesian product)
"soil.preset" = ["dry_sand", "sandy_loam", "clay"]
"terrain.slope_deg" = [5, 10, 15, 20, 25]
[list]                                  # zipped: equal-length lists varied together
[sample]                                # random cases: n, rng_seed, and per key [low, high]
n = 10                                  # (uniform) or {choices = [...]}
rng_seed = 1
"limits.traction_margin" = [0.6, 1.0]
[run]
warm_start = true                       # start cases from their solved neighbours
warm_mode = "second_pass"               # (default) or "chain": see below
start_heading = "holdable"              # or "fixed" (default): see below
```

A varied key is a dotted path into the problem spec (``table.key``); every case is checked with
``problem_from_dict`` before anything runs, so a bad value is reported with its case, not as a
failed solve. ``run.start_heading = "holdable"``: a case whose start state breaks a limit at the
base's start heading (a steeper slope, a weaker soil) starts instead at the nearest heading on the
slope that can be held there, ``HOLD_INSET`` inside the range that can (``Case.note`` says so);
where none can, the start is left as it is and the case is answered "infeasible" before solving.
``run.warm_mode`` (with ``warm_start``; ``trackopt.studies.runner``): "second_pass" (default)
first solves every case from its own default start (independent cases, all in parallel), then
solves each again from the solution of each solved grid neighbour (one varied value away, along
any key) with the homotopy skipped, and keeps the better answer; "chain" starts each case from the
last solved case before it along ``run.continuation`` (cold when that fails), as before round 7.
A case is identified by a hash of its full spec: the same case in another study, or
in the same study run again, has the same id (that is what lets an interrupted study resume).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import random
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validate import check_int, check_keys
from ..io.toml import load_toml, read_toml

_TOP = {"name", "description", "base", "problem", "grid", "list", "sample", "run"}
_RUN = {"warm_start": bool, "continuation": str, "start_heading": str, "warm_mode": str}
_START_HEADINGS = ("fixed", "holdable")
_WARM_MODES = ("chain", "second_pass")
#: How far inside the range of holdable headings a moved start heading is put (rad), so the
#: start does not sit on the limit (at most half the range's width).
HOLD_INSET = math.radians(2.0)


@dataclass(frozen=True)
class Case:
    """One case of a study: its id (hash of the spec), the varied values and the full problem spec."""

    case_id: str
    index: int
    values: dict
    spec: dict = field(repr=False)
    note: str = ""


def case_hash(spec: dict) -> str:
    """A stable 16-hex-digit id of a problem spec (canonical JSON, sorted keys)."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _set_path(spec: dict, path: str, value, where: str) -> None:
    parts = path.split(".")
    if len(parts) < 2 or not all(parts):
        raise ValueError(f"{where}: key {path!r} must be a dotted path 'table.key' into the problem "
                         "(e.g. \"soil.preset\", \"terrain.slope_deg\")")
    node = spec
    for p in parts[:-1]:
        nxt = node.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ValueError(f"{where}: {path!r}: {p!r} is not a table in the problem")
        node = nxt
    node[parts[-1]] = value


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


@dataclass(frozen=True)
class Study:
    """A validated study: base problem spec, varied keys and run options."""

    name: str
    base: dict = field(repr=False)
    grid: dict = field(default_factory=dict)
    zipped: dict = field(default_factory=dict)
    sample: dict = field(default_factory=dict)
    warm_start: bool = True
    continuation: str | None = None
    start_heading: str = "fixed"
    warm_mode: str = "second_pass"
    description: str = ""
    #: folder that relative file names of the problem (``terrain.path``) are relative to: the base
    #: problem file's, else the study file's (None: the current directory)
    base_dir: str | None = None

    @property
    def varied(self) -> list[str]:
        """The varied keys, grid first, then zipped lists, then sampled keys."""
        keys = list(self.grid) + list(self.zipped)
        return keys + [k for k in self.sample if k not in ("n", "rng_seed")]

    def cases(self) -> list[Case]:
        """Expand the study into cases (grid x zipped lists, or the random sample), in an order where
        consecutive cases differ in one key where possible (neighbours for warm starts)."""
        combos: list[dict] = []
        gkeys = list(self.grid)
        grid_iter = itertools.product(*(self.grid[k] for k in gkeys)) if gkeys else [()]
        zkeys = list(self.zipped)
        nz = len(next(iter(self.zipped.values()))) if zkeys else 1
        for g in grid_iter:
            for j in range(nz):
                d = dict(zip(gkeys, g))
                d.update({k: self.zipped[k][j] for k in zkeys})
                combos.append(d)
        if self.sample:
            rng = random.Random(self.sample.get("rng_seed", 0))
            skeys = [k for k in self.sample if k not in ("n", "rng_seed")]
            sampled = []
            for base in combos:
                for _ in range(int(self.sample["n"])):
                    d = dict(base)
                    for k in skeys:
                        r = self.sample[k]
                        d[k] = rng.choice(r["choices"]) if isinstance(r, dict) else rng.uniform(*r)
                    sampled.append(d)
            combos = sampled
        out = []
        for i, values in enumerate(combos):
            spec = copy.deepcopy(self.base)
            for k, v in values.items():
                _set_path(spec, k, v, "study")
            note = ""
            if self.start_heading == "holdable":
                spec, note = _holdable_start(spec, self.base_dir)
            out.append(Case(case_id=case_hash(spec), index=i, values=values, spec=spec, note=note))
        return out

    def validate_cases(self) -> list[Case]:
        """Expand and check every case with ``problem_from_dict``; raises one ValueError naming the
        case and the key."""
        from ..io.problem_file import problem_from_dict

        cases = self.cases()
        if not cases:
            raise ValueError("the study has no cases")
        for c in cases:
            try:
                problem_from_dict(c.spec, base_dir=self.base_dir)
            except ValueError as exc:
                shown = ", ".join(f"{k} = {v!r}" for k, v in c.values.items())
                raise ValueError(f"case {c.index} ({shown}): {exc}") from None
        return cases


def _holdable_start(spec: dict, base_dir) -> tuple[dict, str]:
    """(spec, note): the spec with its start yaw moved to the nearest heading on the slope that
    can be held straight at the start speed, when the given one cannot (module doc)."""
    from ..io.problem_file import problem_from_dict
    from ..limits import straight_margin
    from ..solvers.feasibility import check_state
    from ..solvers.guess import _leg_yaw

    try:
        problem = problem_from_dict(spec, base_dir=base_dir)
    except ValueError:
        return spec, ""                       # validate_cases reports it
    st, ter = problem.start, problem.terrain
    if check_state(problem, "start", st.x, st.y, st.yaw, st.speed) is None:
        return spec, ""
    slope = float(ter.slope(st.x, st.y))
    psi = np.linspace(-math.pi, math.pi, 1441)
    ok = straight_margin(problem, slope, psi, st.speed)[0] >= 0
    if slope < 1e-6 or not ok.any():
        return spec, ""                       # nothing can be held: the pre-check says so
    psi0 = float(ter.heading(st.x, st.y, st.yaw))
    best = None
    for lo, hi in _runs(psi, ok):
        inset = min(HOLD_INSET, 0.5 * (hi - lo))
        cand = min(max(_wrap_near(psi0, lo, hi), lo + inset), hi - inset)
        dist = abs(math.remainder(cand - psi0, 2 * math.pi))
        if best is None or dist < best[0]:
            best = (dist, cand)
    yaw = _leg_yaw(ter, st.x, st.y, best[1])
    out = copy.deepcopy(spec)
    out["start"] = {k: v for k, v in out["start"].items() if k not in ("yaw", "yaw_deg")}
    out["start"]["yaw_deg"] = round(math.degrees(yaw), 3)
    return out, (f"start heading {math.degrees(best[1]):.1f} deg on the slope (the base's "
                 f"{math.degrees(psi0):.1f} deg cannot be held here)")


def _runs(psi, ok):
    """(lo, hi) of each run of True in ``ok`` over the grid ``psi``."""
    runs, start = [], None
    for i, flag in enumerate(ok):
        if flag and start is None:
            start = i
        if (not flag or i == len(ok) - 1) and start is not None:
            runs.append((float(psi[start]), float(psi[i if flag else i - 1])))
            start = None
    return runs


def _wrap_near(a, lo, hi):
    """``a`` shifted by a multiple of 2 pi to lie nearest the middle of [lo, hi]."""
    mid = 0.5 * (lo + hi)
    return mid + math.remainder(a - mid, 2 * math.pi)


def _check_values(where: str, key: str, values) -> list:
    if not isinstance(values, list) or not values:
        raise ValueError(f"{where}.{key!r} must be a non-empty array of values, got {values!r}")
    return values


def study_from_dict(spec: dict, *, name: str = "study", root: Path | None = None) -> Study:
    """Validate a parsed study file and build the ``Study`` (``root``: folder for ``base``)."""
    if not isinstance(spec, dict):
        raise ValueError("a study must be a table")
    check_keys("study", spec, set(_TOP), table=False)
    if "base" not in spec and "problem" not in spec:
        raise ValueError("study: give the base problem as base = \"file.toml\" or an inline [problem]")
    base: dict = {}
    base_dir = None if root is None else str(root)
    if "base" in spec:
        if not isinstance(spec["base"], str):
            raise ValueError(f"study.base must be a path string, got {spec['base']!r}")
        path = Path(spec["base"])
        if not path.is_absolute() and root is not None:
            path = root / path
        base_dir = str(path.parent)
        try:
            base = read_toml(path, "study.base: problem")
        except ValueError as exc:
            raise ValueError(f"study.base {exc}") from None
    if "problem" in spec:
        if not isinstance(spec["problem"], dict):
            raise ValueError("study.problem must be a table of problem tables")
        base = _merge(base, spec["problem"])
    grid = spec.get("grid", {})
    zipped = spec.get("list", {})
    sample = spec.get("sample", {})
    for where, table in (("grid", grid), ("list", zipped), ("sample", sample)):
        if not isinstance(table, dict):
            raise ValueError(f"study.{where} must be a table")
    for k, v in grid.items():
        _check_values("grid", k, v)
    lengths = {k: len(_check_values("list", k, v)) for k, v in zipped.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError("study.list: the arrays must have equal lengths, got "
                         + ", ".join(f"{k} ({n})" for k, n in lengths.items()))
    if sample:
        check_int("study.sample.n", sample.get("n"), 1, 100000)
        check_int("study.sample.rng_seed", sample.get("rng_seed", 0))
        for k, r in sample.items():
            if k in ("n", "rng_seed"):
                continue
            ok = (isinstance(r, list) and len(r) == 2 and all(isinstance(x, (int, float))
                                                               and not isinstance(x, bool) for x in r)
                  and r[0] <= r[1]) or (isinstance(r, dict) and set(r) == {"choices"}
                                        and isinstance(r["choices"], list) and r["choices"])
            if not ok:
                raise ValueError(f"study.sample.{k!r} must be [low, high] (low <= high) or "
                                 f"{{choices = [...]}}, got {r!r}")
    overlap = (set(grid) & set(zipped)) | ((set(grid) | set(zipped)) & (set(sample) - {"n", "rng_seed"}))
    if overlap:
        raise ValueError(f"study: key(s) {', '.join(sorted(overlap))} are varied twice")
    run = spec.get("run", {})
    if not isinstance(run, dict):
        raise ValueError("study.run must be a table")
    check_keys("study.run", run, set(_RUN))
    for k, v in run.items():
        if not isinstance(v, _RUN[k]):
            raise ValueError(f"study.run.{k} must be {_RUN[k].__name__}, got {v!r}")
    if run.get("start_heading", "fixed") not in _START_HEADINGS:
        raise ValueError(f"study.run.start_heading = {run['start_heading']!r}; accepted: "
                         f"{', '.join(map(repr, _START_HEADINGS))}")
    if run.get("warm_mode", "second_pass") not in _WARM_MODES:
        raise ValueError(f"study.run.warm_mode = {run['warm_mode']!r}; accepted: "
                         f"{', '.join(map(repr, _WARM_MODES))}")
    cont = run.get("continuation")
    varied = list(grid) + list(zipped)
    if cont is not None and cont not in varied:
        raise ValueError(f"study.run.continuation = {cont!r} is not a varied key (varied: "
                         f"{', '.join(varied)})")
    for key in list(grid) + list(zipped) + [k for k in sample if k not in ("n", "rng_seed")]:
        _set_path(copy.deepcopy(base), key, None, "study")   # shape check of the path
    return Study(name=spec.get("name", name), base=base, grid=grid, zipped=zipped, sample=sample,
                 warm_start=run.get("warm_start", True), continuation=cont,
                 start_heading=run.get("start_heading", "fixed"),
                 warm_mode=run.get("warm_mode", "second_pass"),
                 description=spec.get("description", ""), base_dir=base_dir)


def load_study(path: str | os.PathLike) -> Study:
    """Read and validate a study TOML file (messages prefixed with the file name)."""
    return load_toml(path, "study", lambda spec, p: study_from_dict(spec, name=p.stem, root=p.parent))
