"""Baladi & Rohani (1981): the armored personnel carrier on New Ground clay.

Left: turning radius against steering ratio, the Table 3 windows (measured; the garbled steering
ratios drawn with their admissible range), the transient model's prediction at each window's
measured steering ratio and speed, model curves at fixed speeds, and the no-slip kinematic radius
(B/2)(e+1)/(e-1) (Fig. 7). Middle and right: a sprocket-speed history in the spirit of test 107
(Fig. 13: accelerate, then hold an outer/inner ratio) and the CG trajectory it produces (Fig. 17).

    python examples/baladi1981_field_data.py --out baladi1981_field_data.png
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import trackopt
from trackopt.models.steady_turn import kinematic_radius, seed004_windows, steady_turn
from trackopt.plots._fig import new_figure, save
from trackopt.simulation import simulate

FT, MPH = 0.3048, 0.44704


def test107_like_history(t, r):
    """Sprocket speeds (rad/s): the inner track accelerates to 22 mph in 60 s and holds; the
    outer/inner ratio rises to 1.09 by 30 s (Fig. 13's filtered records reach ~24 and ~27 mph)."""
    inner = np.interp(t, [0, 60, 125], [0.5, 22.0, 22.0]) * MPH
    ratio = np.interp(t, [0, 10, 30, 125], [1.0, 1.0, 1.09, 1.09])
    return np.column_stack([inner / r, inner * ratio / r])   # left = inner (a left turn)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="baladi1981_field_data.png",
                    help="figure file, or an existing directory to write baladi1981_field_data.png into")
    ap.add_argument("--quick", action="store_true", help="fewer model points (for tests)")
    args = ap.parse_args(argv)
    if os.path.isdir(args.out):
        args.out = os.path.join(args.out, "baladi1981_field_data.png")
    veh, soil = trackopt.vehicles["apc"], trackopt.soils["new_ground_clay"]
    fig, ax = new_figure(1, 3, figsize=(16, 5))
    a, b, c = ax[0]

    print(f"{'test':5} {'e':>5} {'mph':>6} {'R meas ft':>9} {'R model':>8} {'err':>7} "
          f"{'R kin':>7} {'err':>7}  note")
    for w in seed004_windows():
        r = steady_turn(veh, soil, speed=w["speed"], steering_ratio=w["steering_ratio"])
        kin = kinematic_radius(veh.tread, w["steering_ratio"])
        meas = w["radius"]
        note = "e uncertain" if w["steering_ratio_uncertain"] else ""
        print(f"{w['test']:5} {w['steering_ratio']:5.2f} {w['speed'] / MPH:6.2f} {meas / FT:9.1f} "
              f"{r.radius / FT:8.1f} {100 * (r.radius - meas) / meas:+6.0f}% {kin / FT:7.1f} "
              f"{100 * (kin - meas) / meas:+6.0f}%  {note} {'' if r.ok else r.message}")
        e = w["steering_ratio"]
        xerr = [[e - w["steering_ratio_low"]], [w["steering_ratio_high"] - e]]
        a.errorbar([e], [meas / FT], xerr=xerr, fmt="ks", ms=6, capsize=3,
                   mfc="white" if w["steering_ratio_uncertain"] else "k")
        a.plot([e], [r.radius / FT], "C3o", ms=6)
        a.annotate(w["test"], (e, meas / FT), textcoords="offset points", xytext=(5, 4), fontsize=8)
    es = np.linspace(1.03, 1.65, 9 if args.quick else 25)
    for sp, col in ((5.0, "C0"), (8.0, "C2")):
        rr = [steady_turn(veh, soil, speed=sp, steering_ratio=e) for e in es]
        a.plot(es, [x.radius / FT if x.ok else np.nan for x in rr], "-", color=col, lw=1,
               label=f"model at {sp / MPH:.0f} mph")
    a.plot(es, kinematic_radius(veh.tread, es) / FT, "k--", lw=1, label="no-slip kinematic")
    a.plot([], [], "ks", label="Table 3 (open: e reconstructed)")
    a.plot([], [], "C3o", label="model at the window's e and speed")
    a.set_xlabel("steering ratio e (outer / inner track speed)")
    a.set_ylabel("turning radius (ft)")
    a.set_ylim(0, 220)
    a.set_title("Baladi & Rohani 1981, Fig. 7 / Table 3")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)

    t = np.linspace(0.0, 125.0, 251)
    U = test107_like_history(t, veh.sprocket_radius)
    sim = simulate(veh, soil, None, U, t, x0=[0, 0, 0, 0.5 * MPH, 0, 0])
    rim = U * veh.sprocket_radius / MPH
    b.plot(t, rim[:, 1], "C3-", label="outer track (command)")
    b.plot(t, rim[:, 0], "C0-", label="inner track (command)")
    b.plot(t, sim.speed / MPH, "k-", label="CG speed (model)")
    b2 = b.twinx()
    b2.plot(t, sim.outputs["a_y"] / 9.81, "C2:", label="lateral acceleration (g)")
    b2.set_ylabel("lateral acceleration (g)", color="C2")
    b.set_xlabel("time (s)")
    b.set_ylabel("speed (mph)")
    b.set_title(f"test-107-like sprocket history ({sim.status})")
    b.grid(True, alpha=0.3)
    b.legend(fontsize=8, loc="lower right")
    c.plot(sim.x / FT, sim.y / FT, "C3-")
    c.plot(sim.x[0] / FT, sim.y[0] / FT, "ko")
    c.set_aspect("equal", adjustable="box")
    c.set_xlabel("X (ft)")
    c.set_ylabel("Y (ft)")
    c.set_title(f"CG trajectory (Fig. 17); final radius {sim.radius[-1] / FT:.0f} ft")
    c.grid(True, alpha=0.3)
    save(fig, args.out)
    print(f"test-107-like run: {sim.status}, final speed {sim.speed[-1] / MPH:.1f} mph, radius "
          f"{sim.radius[-1] / FT:.0f} ft, lateral acceleration {sim.outputs['a_y'][-1] / 9.81:.3f} g, "
          f"power {sim.power[-1] / 745.7:.0f} hp; simulated {t[-1]:.0f} s in {sim.wall_time:.2f} s")
    print(f"figure written to {args.out}")
    return 0 if sim.status == "ok" else 1


if __name__ == "__main__":
    raise SystemExit(main())
