"""Throughput of a study: serial (one process) vs a local Dask cluster, measured in the same run.

    python benchmarks/bench_sweep.py [--workers 2] [--cases 16] [--intervals 40]

Prints a table: cases, wall time, cases per minute, speed-up against serial, and the peak resident
memory of each worker process. Goal: >= 1.7x on 2 cores.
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--cases", type=int, default=16)
    ap.add_argument("--intervals", type=int, default=40)
    args = ap.parse_args()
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
