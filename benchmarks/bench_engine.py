"""Speed, iterations and energy of the quasi-steady OCP engine against the engine of an earlier
commit (the baseline), measured in the same run, case by case (not a test: no timing assertions).

    python benchmarks/bench_engine.py                          # plane problems + interval sweeps
    python benchmarks/bench_engine.py --dem                    # also the shipped Jacksboro routes
    python benchmarks/bench_engine.py --baseline /path/to/checkout --out table.txt
    python benchmarks/bench_engine.py --only steep_climb_switchback:100 uturn_20deg

Every case runs in a fresh subprocess, first with this checkout's package and then with the
baseline's on ``PYTHONPATH`` (default: a ``git worktree`` of commit ``BASELINE_COMMIT``, created
under the system temporary directory when missing). Columns: IPOPT iterations (summed over
restarts and mesh refinements) and, after "+", those of the minimum-time first stage of an
energy solve; CPU per iteration of the final solve (ms); build and solve wall times (s, from
``Result.stats``; the solve includes the first stage; a seeded problem's solve time is that of
its final attempt); ``cpu``: the final IPOPT solve's CPU (``stats["solve_cpu"]``; ``*``: the
whole call's, for an engine that does not report it); ``call``: the CPU of the whole
``trackopt.solve`` call (build, every stage, re-check; not the C compiler's own processes);
the energy (MJ) and, per case, the ratios reference / new of the final solve's CPU (``cpu x``),
the whole call's CPU (``call x``) and the solve's wall time (``wall x``), and the relative
energy difference. ``--cold`` empties the cache of compiled point functions for every solve.
A case that does not finish within ``--timeout`` seconds is reported as "timeout".
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _cases import plane_problems

ROOT = Path(__file__).resolve().parents[1]
#: The engine as it stood before the implicit-slip transcription.
BASELINE_COMMIT = "f4805a4"
#: Problems solved at 50/100/200/400 intervals besides their shipped intervals.
SWEEP = ("steep_climb_switchback", "uturn_20deg", "side_slope_traverse")
SWEEP_INTERVALS = (50, 100, 200, 400)

_WORKER = r"""
import json, sys, time
import trackopt
name, n = sys.argv[1], int(sys.argv[2])
p = trackopt.load_problem(name)
if n > 0:
    p = p.with_options(intervals=n)
c0, t0 = time.process_time(), time.perf_counter()
r = trackopt.solve(p)
cpu, wall = time.process_time() - c0, time.perf_counter() - t0
s = r.stats
# the attempts (restarts, refinements): on the Result (this engine) or in its stats (f4805a4)
hist = [h if isinstance(h, dict) else h.__dict__
        for h in (getattr(r, "refinements", None) or s.get("refinements") or [])]
it = sum(h.get("iterations") or 0 for h in hist) if hist else s.get("iterations", 0)
build = s.get("build_time", 0.0)
# the solve's CPU is recorded for the final attempt only: with several, the process's CPU
solve_cpu = None if hist else s.get("solve_cpu")
print("RESULT " + json.dumps(dict(status=r.status, iterations=int(it or 0), build=float(build),
      solve=float(s.get("solve_time", 0.0)), cpu=float(cpu), wall=float(wall),
      solve_cpu=None if solve_cpu is None else float(solve_cpu),
      energy=float(r.energy), duration=float(r.duration), intervals=int(s.get("intervals", 0)),
      restarted=int(s.get("restarted") or 0), compiled=(s.get("compiled") or {}).get("kind"),
      first_stage=int((s.get("homotopy") or {}).get("iterations") or 0),
      attempts=len(hist) or 1)))
"""


def dem_problems():
    return sorted(f.stem for f in (ROOT / "problems").glob("jacksboro_*.toml"))


def ensure_baseline(path: str | None) -> Path:
    """The baseline checkout: ``path``, or a git worktree of ``BASELINE_COMMIT``."""
    if path:
        return Path(path)
    wt = Path(tempfile.gettempdir()) / f"trackopt-baseline-{BASELINE_COMMIT}"
    if not (wt / "trackopt").is_dir():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                        BASELINE_COMMIT], check=True, capture_output=True)
    return wt


def run_case(pkg_root: Path, name: str, n: int, timeout: float, cold: bool = False) -> dict:
    """Solve one case in a subprocess with ``pkg_root`` first on PYTHONPATH; ``cold``: with an
    empty cache of compiled point functions (``TRACKOPT_CACHE``), so the build includes the
    compiler."""
    env = dict(os.environ, PYTHONPATH=str(pkg_root), MPLBACKEND="Agg")
    prob = ROOT / "problems" / f"{name}.toml"
    with tempfile.TemporaryDirectory(prefix="trackopt-cold-") as cache:
        if cold:
            env["TRACKOPT_CACHE"] = cache
        try:
            cp = subprocess.run([sys.executable, "-c", _WORKER, str(prob), str(n)], env=env,
                                capture_output=True, text=True, timeout=timeout,
                                cwd=str(pkg_root))
        except subprocess.TimeoutExpired:
            return dict(status="timeout")
    for line in cp.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return dict(status="error: " + (cp.stderr.strip().splitlines() or ["?"])[-1][:80])


def _fmt(r: dict) -> str:
    if "iterations" not in r:
        return f"{r['status'][:10]:>10} {'':>8} {'':>7} {'':>6} {'':>7} {'':>7} {'':>6} {'':>9}"
    it = r["iterations"]
    its = f"{it}+{r['first_stage']}" if r.get("first_stage") else f"{it}"
    # CPU of the solve where the engine reports it (else the whole process's CPU, marked *)
    cpu = r.get("solve_cpu")
    mark = " "
    if cpu is None:
        cpu, mark = r["cpu"], "*"
    ms = 1000.0 * cpu / it if it else float("nan")
    e = r["energy"] / 1e6 if r["energy"] == r["energy"] else float("nan")
    return (f"{r['status'][:10]:>10} {its:>8} {ms:>7.1f} {r['build']:>6.2f} {r['solve']:>7.2f} "
            f"{cpu:>6.2f}{mark} {r['cpu']:>6.2f} {e:>9.4f}")


HEADER = (f"{'case':<24} {'N':>4} {'engine':>8} | {'status':>10} {'iter':>8} {'ms/it':>7} "
          f"{'build':>6} {'solve':>7} {'cpu':>7} {'call':>6} {'E [MJ]':>9} | {'cpu x':>6} "
          f"{'call x':>6} {'wall x':>6} {'dE %':>7}")


def _ratio(a, b, key):
    if key == "call":           # the CPU of the whole trackopt.solve call, every engine
        va, vb = a.get("cpu"), b.get("cpu")
    else:
        va = a.get("solve_cpu") if key == "cpu" else a.get("solve")
        vb = b.get("solve_cpu") if key == "cpu" else b.get("solve")
    if key == "cpu" and vb is None and "cpu" in b:
        vb = b["cpu"]
    if va and vb:
        return f"{vb / va:.1f}x"
    if va and b.get("status") == "timeout":
        return "> t/o"
    return ""


def row(name, n, label, res, new) -> str:
    """One engine's line of a case; the ratios are that engine's time / the new engine's."""
    cx = kx = wx = de = ""
    if res is not new:
        cx, kx, wx = _ratio(new, res, "cpu"), _ratio(new, res, "call"), _ratio(new, res, "wall")
        if "energy" in new and "energy" in res and res["energy"] == res["energy"] and res["energy"]:
            de = f"{100.0 * (new['energy'] - res['energy']) / abs(res['energy']):+.2f}"
    return (f"{name:<24} {n if n else '-':>4} {label:>8} | {_fmt(res)} | {cx:>6} {kx:>6} "
            f"{wx:>6} {de:>7}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", help="checkout of the baseline engine (default: a git worktree "
                    f"of {BASELINE_COMMIT})")
    ap.add_argument("--start", help="a second reference checkout (e.g. the start of a round of "
                    "work), measured in the same run")
    ap.add_argument("--no-baseline", action="store_true", help="measure this checkout only")
    ap.add_argument("--dem", action="store_true", help="also the shipped Jacksboro routes (minutes)")
    ap.add_argument("--only", nargs="*", help="cases as name or name:intervals")
    ap.add_argument("--timeout", type=float, default=300.0, help="per solve, s (default 300)")
    ap.add_argument("--out", help="also write the table to this file")
    ap.add_argument("--cold", action="store_true", help="each solve with an empty cache of "
                    "compiled point functions (the build then includes the compiler)")
    a = ap.parse_args(argv)

    cases = []
    if a.only:
        for c in a.only:
            name, _, n = c.partition(":")
            cases.append((name, int(n) if n else 0))
    else:
        cases += [(name, 0) for name in plane_problems()]
        cases += [(name, n) for name in SWEEP for n in SWEEP_INTERVALS]
        if a.dem:
            cases += [(name, 0) for name in dem_problems()]
    base_root = None if a.no_baseline else ensure_baseline(a.baseline)
    refs = [("base", base_root)] if base_root else []
    if a.start:
        refs.append(("start", Path(a.start)))
    lines = [f"# bench_engine {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}  new: {ROOT}  "
             + "  ".join(f"{k}: {v}" for k, v in refs)
             + ("  cold cache" if a.cold else "")
             + f"  load average {os.getloadavg()[0]:.2f}  (N '-': the problem's own intervals; "
               "ratios: reference time / new time)", HEADER]
    print("\n".join(lines), flush=True)
    ratios = {k: [] for k, _ in refs}
    calls = {k: [] for k, _ in refs}
    for name, n in cases:
        new = run_case(ROOT, name, n, a.timeout, a.cold)
        lines.append(row(name, n, "new", new, new))
        print(lines[-1], flush=True)
        for label, root in refs:
            res = run_case(root, name, n, a.timeout, a.cold)
            lines.append(row(name, n, label, res, new))
            print(lines[-1], flush=True)
            if "solve" in new and "solve" in res and new["solve"] > 0:
                ratios[label].append(res["solve"] / new["solve"])
            if new.get("cpu") and res.get("cpu") and new.get("iterations"):
                calls[label].append(res["cpu"] / new["cpu"])
    for label, rs in ratios.items():
        if rs:
            lines.append(f"# median wall speed-up ({label} solve / new solve) over {len(rs)} cases: "
                         f"{statistics.median(rs):.1f}x")
            print(lines[-1])
    for label, rs in calls.items():
        if rs:
            lines.append(f"# median CPU speed-up of the whole call ({label} / new) over {len(rs)} "
                         f"cases: {statistics.median(rs):.1f}x")
            print(lines[-1])
    lines.append(f"# load average at the end {os.getloadavg()[0]:.2f}")
    if a.out:
        Path(a.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
