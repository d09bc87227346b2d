"""Throughput of a study: serial (one process) vs a local Dask cluster, measured in the same run;
or the per-case account of a study file.

    python benchmarks/bench_sweep.py [--workers 2] [--cases 16] [--intervals 40]
    python benchmarks/bench_sweep.py --study problems/study_switchback_soils.toml --out DIR
                                     [--serial | --workers 2] [--set run.KEY=VALUE ...]
    python benchmarks/bench_sweep.py --table DIR

The first prints a table: cases, wall time, cases per minute, speed-up against serial, and the
peak resident memory of each worker process. Goal: >= 1.7x on 2 cores.

``--study`` runs the study into DIR (``--set`` overrides its ``[run]`` options, e.g.
``--set warm_start=false``) and prints, as ``--table`` does for a finished DIR, one line per case:
status, CPU (the worker's and its C compiler's: on a shared machine steadier than wall time),
IPOPT iterations of every stage, the case the warm start came from, and the totals; then the
critical path on 2 workers: the longest chain's CPU (the cases warm-started one after the other
must run in turn), a lower bound on the study's wall time on an idle machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from trackopt.studies import run_study, study_from_dict


def make_study(n_cases: int, intervals: int):
    slopes = [2.0 + 14.0 * k / max(n_cases // 2 - 1, 1) for k in range(n_cases // 2)]
    base = {
        "vehicle": {"preset": "tang2017"}, "soil": {"preset": "dry_sand"},
        "terrain": {"type": "plane", "slope_deg": 5.0},
        "start": {"x": 0.0, "y": 0.0, "yaw_deg": 90.0, "speed": 1.0}, "goal": {"x": 0.0, "y": 80.0},
        "objective": {"type": "energy"}, "solver": {"intervals": intervals},
    }
    return study_from_dict({"name": "bench", "problem": base,
                            "grid": {"soil.preset": ["dry_sand", "sandy_loam"],
                                     "terrain.slope_deg": slopes},
                            "run": {"warm_start": False}})


def _burn(n: int) -> float:
    s = 0.0
    for i in range(n):
        s += i * 0.5
    return s


def machine_parallel_speedup(workers: int, n: int = 10_000_000) -> float:
    """What this machine gives a perfectly parallel CPU-bound job in ``workers`` processes: the
    ceiling for any study speed-up (shared VMs often give less than the core count)."""
    import multiprocessing as mp
    t = time.perf_counter()
    for _ in range(workers):
        _burn(n)
    serial = time.perf_counter() - t
    with mp.get_context("spawn").Pool(workers) as pool:
        pool.map(_burn, [1000] * workers)   # start-up outside the timing
        t = time.perf_counter()
        pool.map(_burn, [n] * workers)
        parallel = time.perf_counter() - t
    return serial / parallel


def worker_memory(client) -> list[float]:
    def rss():
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # MiB (Linux: KiB)
    return sorted(client.run(rss).values())


def _short(v) -> str:
    return {"dry_sand": "dry sand", "sandy_loam": "sandy loam"}.get(v, str(v)) if isinstance(v, str) \
        else f"{v:g}"


def case_table(out_dir) -> str:
    """The per-case account of a finished study folder (module doc)."""
    import json
    from pathlib import Path

    recs = [json.loads(p.read_text()) for p in sorted(Path(out_dir, "cases").glob("*.json"))]
    recs.sort(key=lambda d: d["index"])
    lines = [f"{'case':<24}{'status':<11}{'CPU s':>7}{'gcc s':>7}{'iters':>7}  "
             f"{'warm from':<22}stages"]
    tot_cpu = tot_cc = tot_it = 0.0
    chains: dict = {}
    for d in recs:
        r = d["row"]
        vals = list(d["values"].values())
        name = " ".join(_short(v) for v in vals)
        cpu = r.get("cpu_time") or 0.0
        cc = r.get("compile_cpu") or 0.0
        its = r.get("iterations_all") or 0
        tot_cpu, tot_cc, tot_it = tot_cpu + cpu, tot_cc + cc, tot_it + its
        chains[tuple(vals[:-1])] = chains.get(tuple(vals[:-1]), 0.0) + cpu
        wf = " ".join(_short(v.split(" = ")[1].strip("'")) for v in (r.get("warm_from") or "").split(", ")
                      if " = " in v)
        lines.append(f"{name:<24}{r['status']:<11}{cpu:7.1f}{cc:7.1f}{its:7d}  {wf or '-':<22}"
                     f"{r.get('stages') or ''}")
    lines.append(f"{'total':<24}{'':<11}{tot_cpu:7.1f}{tot_cc:7.1f}{int(tot_it):7d}")
    if chains:
        longest = max(chains.items(), key=lambda kv: kv[1])
        one = max((d["row"].get("cpu_time") or 0.0) for d in recs)
        lines.append("CPU per chain (first keys): " + ", ".join(
            f"{' '.join(_short(v) for v in k)} {c:.1f} s" for k, c in chains.items())
            + f"; on 2 workers the wall time is at least max(the longest chain {longest[1]:.1f} "
              f"(warm_mode \"chain\"), or the longest case {one:.1f} (\"second_pass\", no warm "
              f"start), half the CPU {tot_cpu / 2:.1f}) s")
    return "\n".join(lines)


def run_file(args) -> None:
    """``--study``: run a study file (``--set`` run options) and print its case table."""
    import resource
    from trackopt.io.toml import read_toml
    from trackopt.studies import study_from_dict
    from pathlib import Path

    path = Path(args.study)
    spec = read_toml(path, "study")
    for item in args.set or []:
        k, _, v = item.partition("=")
        spec.setdefault("run", {})[k.removeprefix("run.")] = (
            {"true": True, "false": False}.get(v.lower(), v))
    study = study_from_dict(spec, name=path.stem, root=path.parent)
    t, c = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    c0 = time.process_time()
    rows = run_study(study, args.out, serial=args.serial, workers=args.workers, progress=False)
    wall = time.perf_counter() - t
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - c0 + (ch.ru_utime + ch.ru_stime) - (c.ru_utime + c.ru_stime)
    print(case_table(args.out))
    print(f"{len(rows)} cases, " + ", ".join(f"{sum(r['status'] == s for r in rows)} {s}" for s in
                                             dict.fromkeys(r["status"] for r in rows))
          + f"; wall {wall:.1f} s, CPU {cpu:.1f} s (this process and its children), load "
          + " ".join(f"{x:.1f}" for x in os.getloadavg()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--cases", type=int, default=16)
    ap.add_argument("--intervals", type=int, default=40)
    ap.add_argument("--study", help="a study file to run and account for case by case")
    ap.add_argument("--out", help="with --study: the output folder")
    ap.add_argument("--serial", action="store_true", help="with --study: one process")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="with --study: a run option")
    ap.add_argument("--table", metavar="DIR", help="print the case table of a finished study folder")
    args = ap.parse_args()
    if args.table:
        print(case_table(args.table))
        return
    if args.study:
        run_file(args)
        return
    study = make_study(args.cases, args.intervals)
    n = len(study.cases())

    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        rows = run_study(study, d, serial=True, progress=False)
        t_serial = time.perf_counter() - t
    ok_serial = sum(r["status"] == "optimal" for r in rows)

    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
        addr = cluster.scheduler_address
        # warm the workers (imports), as a long study would amortise them
        client.run(lambda: __import__("trackopt.solvers"))
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            rows = run_study(study, d, scheduler=addr, progress=False)
            t_dask = time.perf_counter() - t
        mem = worker_memory(client)
    ok_dask = sum(r["status"] == "optimal" for r in rows)

    ceiling = machine_parallel_speedup(args.workers)
    print(f"{n} cases (energy traverses, {args.intervals} intervals), {args.workers} workers")
    print(f"{'mode':<22}{'wall s':>8}{'cases/min':>11}{'speed-up':>10}{'optimal':>9}")
    print(f"{'serial (1 process)':<22}{t_serial:8.2f}{60 * n / t_serial:11.1f}{1.0:10.2f}{ok_serial:9d}")
    print(f"{'dask local cluster':<22}{t_dask:8.2f}{60 * n / t_dask:11.1f}{t_serial / t_dask:10.2f}{ok_dask:9d}")
    print(f"{'ideal (CPU loop)':<22}{'':>8}{'':>11}{ceiling:10.2f}   <- this machine's ceiling")
    print(f"parallel efficiency of the study vs that ceiling: {t_serial / t_dask / ceiling:.0%}")
    print("peak RSS per worker (MiB): " + ", ".join(f"{m:.0f}" for m in mem))


if __name__ == "__main__":
    main()
