"""Speed and accuracy of the transient 3-DOF model, measured in one run.

    python benchmarks/bench_transient.py [--repeat 5]

Prints three tables:
1. milliseconds per steady turn (``trackopt.steady_turn``, continuation from straight running),
   first call (builds the CasADi functions) and the median of the warm calls, with the ratio to
   a baseline measured in the same run: one Newton solve of the same equations from the
   straight-running guess, no continuation (which is what continuation costs on top);
2. simulation wall seconds per simulated second (``trackopt.simulate``, CVODES);
3. quadrature accuracy against node count (relative error of Fx, Fy, Mz against a 96 x 24
   reference per panel) and the cost of one track-force evaluation.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import trackopt
from trackopt.models.pressure import Trapezoid, Uniform
from trackopt.models.steady_turn import _functions, _newton, steady_turn
from trackopt.models.track_terrain import (DEFAULT_NODES, Regularisation, track_forces,
                                           track_forces_function)
from trackopt.simulation import simulate


def timed(fn, repeat):
    t0 = time.perf_counter()
    first = fn()
    cold = time.perf_counter() - t0
    warm = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        warm.append(time.perf_counter() - t0)
    return first, cold, statistics.median(warm)


def bench_turns(repeat):
    cases = [
        ("tang2017 / tang_sand, 55 km/h, du/u 0.05", "tang2017", "tang_sand",
         dict(speed=55 / 3.6, speed_difference_ratio=0.05, pressure="uniform")),
        ("tang2017 / tang_sand, 70 km/h, du/u 0.10", "tang2017", "tang_sand",
         dict(speed=70 / 3.6, speed_difference_ratio=0.10, pressure="uniform")),
        ("tang2017 / tang_sand, 70 km/h, du/u 0.15 (*)", "tang2017", "tang_sand",
         dict(speed=70 / 3.6, speed_difference_ratio=0.15, pressure="uniform")),
        ("apc / new_ground_clay, test 110 window", "apc", "new_ground_clay",
         dict(speed=7.188, steering_ratio=1.26)),
        ("apc / new_ground_clay, test 109a window", "apc", "new_ground_clay",
         dict(speed=7.032, steering_ratio=1.12)),
    ]
    print("\n1. steady turn (ms per solve)")
    print(f"{'case':44} {'first':>8} {'warm':>8} {'iters':>6} {'1 Newton':>9} {'ratio':>6}  status")
    for name, v, s, kw in cases:
        veh, soil = trackopt.vehicles[v], trackopt.soils[s]
        r, cold, warm = timed(lambda: steady_turn(veh, soil, **kw), repeat)
        pr = Uniform() if kw.get("pressure") == "uniform" else Trapezoid()
        fres, _, _ = _functions(veh, soil, pr, DEFAULT_NODES, Regularisation())
        from trackopt.models.steady_turn import steering_ratio_to_difference
        delta = kw.get("speed_difference_ratio")
        if delta is None:
            delta = steering_ratio_to_difference(kw["steering_ratio"])
        p = np.array([kw["speed"], delta, 0.0, 0.0, 0.0])
        (_, _, _, ok), _, base = timed(lambda: _newton(fres, [0.0, 0.0, kw["speed"]], p), repeat)
        print(f"{name:44} {cold * 1e3:8.1f} {warm * 1e3:8.2f} {r.iterations:6d} "
              f"{base * 1e3:9.2f} {warm / base:6.1f}  {r.status}"
              + ("" if ok else " (plain Newton failed)"))
    print("(*) past the fold of the steady branch (Jacobian singular at du/u = 0.1235, a_y = 0.6 g):"
          " reported as failed, the time is that of finding the end of the branch")


def bench_simulation():
    print("\n2. simulation (wall s per simulated s, CVODES rtol 1e-7)")
    print(f"{'case':44} {'sim s':>6} {'samples':>8} {'wall s':>7} {'wall/sim':>9}  status")
    veh, soil = trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"]
    r = veh.sprocket_radius
    t = np.linspace(0, 20, 201)
    U = np.column_stack([np.full(t.size, 9.75 / r), np.full(t.size, 10.25 / r)])
    simulate(veh, soil, None, U[:3], t[:3])      # build once
    sim = simulate(veh, soil, None, U, t, x0=[0, 0, 0, 10.0, 0, 0])
    print(f"{'tang2017 / tang_sand, steady turn at 10 m/s':44} {t[-1]:6.0f} {t.size:8d} "
          f"{sim.wall_time:7.2f} {sim.wall_time / t[-1]:9.3f}  {sim.status}")
    veh, soil = trackopt.vehicles["apc"], trackopt.soils["new_ground_clay"]
    r = veh.sprocket_radius
    t = np.linspace(0, 125, 251)
    inner = np.interp(t, [0, 60, 125], [0.5, 22.0, 22.0]) * 0.44704
    ratio = np.interp(t, [0, 10, 30, 125], [1.0, 1.0, 1.09, 1.09])
    U = np.column_stack([inner / r, inner * ratio / r])
    simulate(veh, soil, None, U[:3], t[:3])
    sim = simulate(veh, soil, None, U, t, x0=[0, 0, 0, 0.5 * 0.44704, 0, 0])
    print(f"{'apc / new_ground_clay, test-107-like history':44} {t[-1]:6.0f} {t.size:8d} "
          f"{sim.wall_time:7.2f} {sim.wall_time / t[-1]:9.3f}  {sim.status}")


def bench_quadrature(repeat):
    print("\n3. quadrature accuracy vs Gauss nodes per panel (max relative error of Fx, Fy, Mz/L "
          "against 96 x 24)")
    tang, sand = trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"]
    apc, clay = trackopt.vehicles["apc"], trackopt.soils["new_ground_clay"]
    cases = {
        "tang outer track, 55 km/h turn": (tang, sand, dict(u_t=15.49, v_t=-0.26, omega=0.24,
                                                            rim_speed=15.64)),
        "apc inner track, clay (K = 0.5 mm)": (apc, clay, dict(u_t=6.8, v_t=-0.4, omega=0.3,
                                                               rim_speed=6.7)),
        "slip point inside the patch": (tang, sand, dict(u_t=10.0, v_t=0.1, omega=0.5,
                                                         rim_speed=10.02)),
    }
    node_list = [(4, 2), (6, 2), (8, 3), (10, 3), (12, 3), (16, 4), (24, 6)]
    print(f"{'nodes':>8} " + " ".join(f"{n[:34]:>34}" for n in cases) + f" {'us/eval':>8}")
    refs = {}
    for name, (veh, soil, kw) in cases.items():
        refs[name] = np.array(track_forces(soil, length=veh.contact_length, width=veh.track_width,
                                           normal_load=veh.weight / 2, nodes=(96, 24), **kw), float)
    for nodes in node_list:
        errs = []
        for name, (veh, soil, kw) in cases.items():
            got = np.array(track_forces(soil, length=veh.contact_length, width=veh.track_width,
                                        normal_load=veh.weight / 2, nodes=nodes, **kw), float)
            sc = np.array([1, 1, 1 / veh.contact_length])
            errs.append(np.max(np.abs(got - refs[name]) * sc) / np.max(np.abs(refs[name] * sc)))
        f = track_forces_function(sand, tang.contact_length, tang.track_width, Uniform(), nodes)
        args = (15.49, -0.26, 0.24, 15.64, tang.weight / 2, 0.0)
        f(*args)
        t0 = time.perf_counter()
        for _ in range(200 * repeat):
            f(*args)
        us = (time.perf_counter() - t0) / (200 * repeat) * 1e6
        mark = " (default)" if tuple(nodes) == tuple(DEFAULT_NODES) else ""
        print(f"{str(nodes):>8} " + " ".join(f"{e:34.1e}" for e in errs) + f" {us:8.1f}{mark}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="warm repetitions (median)")
    args = ap.parse_args()
    bench_turns(args.repeat)
    bench_simulation()
    bench_quadrature(args.repeat)


if __name__ == "__main__":
    main()
