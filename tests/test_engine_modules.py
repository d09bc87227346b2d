"""The quasi-steady engine's modules (collocation.py split in round 8): each constant defined in
one module, read by the others as ``module.NAME`` (never imported by name, which would freeze a
copy that ``monkeypatch`` and the benchmarks' ``--variant`` could not reach), and the benchmarks'
lookup of a constant's module."""

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ENGINE = ("ipopt_run", "point_functions", "transcription", "collocation")


def _tree(m):
    return ast.parse((ROOT / "trackopt" / "solvers" / f"{m}.py").read_text())


def _constants(m):
    out = set()
    for s in _tree(m).body:
        targets = s.targets if isinstance(s, ast.Assign) else [s.target] if isinstance(s, ast.AnnAssign) else []
        out |= {t.id for t in targets if isinstance(t, ast.Name) and t.id.lstrip("_").isupper()}
    return out


def test_each_engine_constant_is_defined_in_one_module():
    seen = {}
    for m in ENGINE:
        for n in _constants(m):
            assert n not in seen, f"{n} in {seen.get(n)} and {m}"
            seen[n] = m
    assert {"LENGTH_SCALE", "CONTROLS", "STAGE_FRACTION"} <= set(seen)


def test_no_engine_module_imports_a_constant_of_another_by_name():
    consts = {n: m for m in ENGINE for n in _constants(m)}
    for m in ENGINE:
        for node in ast.walk(_tree(m)):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module in ENGINE:
                frozen = [a.name for a in node.names if a.name in consts]
                assert not frozen, f"{m} imports {frozen} from {node.module} by name"


def test_the_benchmarks_find_the_module_of_a_constant(monkeypatch):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from _cases import engine_module, set_engine_constant
    finally:
        sys.path.pop(0)
    from trackopt.solvers import collocation, point_functions, transcription

    assert engine_module("CONTROLS") is transcription
    assert engine_module("COMPILE_POINTS") is point_functions
    assert engine_module("STAGE_FRACTION") is collocation
    assert engine_module("_solve") is transcription        # defined there, imported by none
    monkeypatch.setattr(transcription, "CONTROLS", transcription.CONTROLS)
    set_engine_constant("CONTROLS", "linear")
    assert transcription.CONTROLS == "linear"
    with pytest.raises(ValueError):
        set_engine_constant("NO_SUCH_CONSTANT", 1)
