"""The shipped problems the engine benchmarks run (``bench_engine.py``, ``bench_convergence.py``)."""

from __future__ import annotations

import sys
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
