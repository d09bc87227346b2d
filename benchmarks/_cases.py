"""What the engine benchmarks share: the shipped problems they run (``bench_engine.py``,
``bench_convergence.py``) and the fresh-process worker call (``bench_heldout.py``,
``bench_starts.py``)."""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def plane_problems() -> list[str]:
    """Names (sorted) of the shipped quasi-steady problems on analytic terrain, read with this
    checkout's trackopt."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import trackopt

    out = []
    for f in sorted((ROOT / "problems").glob("*.toml")):
        try:
            p = trackopt.load_problem(f)
        except Exception:      # noqa: BLE001 - a study file or a DEM problem without its data
            continue
        if p.model.type == "quasi_steady" and type(p.terrain).__name__ != "ElevationGrid":
            out.append(f.stem)
    return out


def run_worker(checkout: Path, worker: str, args: list[str], timeout: float) -> dict:
    """Run ``python -c worker *args`` in a fresh process with ``checkout`` first on the path (and
    as the working directory, since ``python -c`` puts it first on sys.path); the dict of its
    ``RESULT {json}`` line with ``wall`` (s) added, else status "timeout" or "error" with the
    last line of its stderr."""
    env = dict(os.environ, PYTHONPATH=str(checkout), MPLBACKEND="Agg")
    t0 = time.perf_counter()
    try:
        cp = subprocess.run([sys.executable, "-c", worker, *args], capture_output=True, text=True,
                            timeout=timeout, env=env, cwd=str(checkout))
    except subprocess.TimeoutExpired:
        return dict(status="timeout", wall=time.perf_counter() - t0)
    for line in cp.stdout.splitlines():
        if line.startswith("RESULT "):
            return dict(json.loads(line[7:]), wall=time.perf_counter() - t0)
    tail = (cp.stderr.strip().splitlines() or ["?"])[-1]
    return dict(status="error", message=tail[:100], wall=time.perf_counter() - t0)


#: The modules of the quasi-steady engine, bottom up (collocation.py split in round 8); a
#: checkout from before has only "collocation" (the worker code runs on other checkouts too).
ENGINE_MODULES = ("ipopt_run", "point_functions", "transcription", "collocation")


def engine_module(name: str):
    """The module of ``trackopt.solvers`` whose code reads the engine name ``name`` (a constant,
    or a function the engine calls): the one that defines it, else the one that imports it;
    ValueError when no engine module or several have it."""
    import importlib

    own, other = [], []
    for m in ENGINE_MODULES:
        try:
            mod = importlib.import_module(f"trackopt.solvers.{m}")
        except ModuleNotFoundError:
            continue
        if name in vars(mod):
            v = vars(mod)[name]
            home = getattr(v, "__module__", None) if callable(v) else mod.__name__
            (own if home in (mod.__name__, None) else other).append(mod)
    found = own or other
    if len(found) != 1:
        raise ValueError(f"{name}: in {len(found)} engine modules ({[m.__name__ for m in found]}); "
                         f"known ones: {ENGINE_MODULES}")
    return found[0]


def set_engine_constant(name: str, value) -> None:
    """Set an engine constant (a ``--variant NAME=JSON``) in the one module that reads it."""
    setattr(engine_module(name), name, value)


class Engine:
    """The engine's names as attributes, as ``trackopt.solvers.collocation``'s were before its
    split: reading or setting a constant ``NAME`` (``setattr(Engine(), NAME, value)``) reaches the
    module that reads it (``engine_module``). A function is set in its defining module only: a
    module that imported it by name (``from .point_functions import _point_function``) keeps its
    own reference, so a spy on such a function must be set there too."""

    def __getattr__(self, name):
        return getattr(engine_module(name), name)

    def __setattr__(self, name, value):
        setattr(engine_module(name), name, value)


#: The source of ``engine_module``, ``set_engine_constant`` and ``Engine`` for the benchmarks'
#: worker code (``python -c``, run on any checkout).
ENGINE_LOOKUP = (f"ENGINE_MODULES = {ENGINE_MODULES!r}\n" + inspect.getsource(engine_module)
                 + inspect.getsource(set_engine_constant) + inspect.getsource(Engine))
