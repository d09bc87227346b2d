"""What the engine benchmarks share: the shipped problems they run (``bench_engine.py``,
``bench_convergence.py``) and the fresh-process worker call (``bench_heldout.py``,
``bench_starts.py``)."""

from __future__ import annotations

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
