"""Tang et al. (2017) §5: under-steer parameter (eq. 27) and yaw-velocity gain against
speed for the Table 1 vehicle on the Table 2 sand, beside the paper's values.

Draws Fig. 10 (dual-trapezoid pressure, k = -0.4 ... 0.2 1/m) and Fig. 13 (CG position l_x =
0, 0.2, 0.4 m rearward) as yaw-velocity gain omega / (Delta u/u) against speed at
Delta u/u = 0.05, and the under-steer parameters at 55 km/h against the paper's.

    python examples/tang2017_understeer.py --out tang2017_understeer.png [--quick]
"""

from __future__ import annotations

import argparse
import os
import math

import numpy as np

import trackopt
from trackopt.models.steady_turn import understeer_parameter, yaw_velocity_gain
from trackopt.plots._fig import new_figure, save

PAPER_DUAL = {-0.4: 4.1, -0.2: 5.57, 0.0: 9.23, 0.2: 11.38}
PAPER_LX = {0.0: 9.23, 0.2: 7.5}
DELTA = 0.05


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="tang2017_understeer.png",
                    help="figure file, or an existing directory to write tang2017_understeer.png into")
    ap.add_argument("--quick", action="store_true", help="fewer speeds (for tests)")
    args = ap.parse_args(argv)
    if os.path.isdir(args.out):
        args.out = os.path.join(args.out, "tang2017_understeer.png")
    veh, soil = trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"]
    kmh = np.linspace(40, 70, 4 if args.quick else 13)
    speeds = kmh / 3.6
    v55 = 55 / 3.6

    fig, ax = new_figure(1, 3, figsize=(15, 4.6))
    a, b, c = ax[0]
    rows = []
    for k, paper in PAPER_DUAL.items():
        pr = "uniform" if k == 0 else f"dual:{k}"
        g = yaw_velocity_gain(veh, soil, speeds=speeds, speed_difference_ratio=DELTA, pressure=pr)
        a.plot(kmh, g, "o-", ms=3, label=f"k = {k:+.1f} 1/m")
        ours = understeer_parameter(veh, soil, speed=v55, speed_difference_ratio=DELTA, pressure=pr)
        rows.append((f"dual trapezoid k = {k:+.1f}", paper, ours))
    for lx in (0.0, 0.2, 0.4):
        v = veh.replace(cg_offset=-lx)   # Tang's l_x is positive rearward (eq. 13)
        g = yaw_velocity_gain(v, soil, speeds=speeds, speed_difference_ratio=DELTA, pressure="uniform")
        b.plot(kmh, g, "o-", ms=3, label=f"l_x = {lx:.1f} m (CG behind centre)")
        if lx in PAPER_LX and lx != 0.0:
            ours = understeer_parameter(v, soil, speed=v55, speed_difference_ratio=DELTA,
                                        pressure="uniform")
            rows.append((f"uniform, l_x = {lx:.1f} m rearward", PAPER_LX[lx], ours))
    kin = speeds / veh.tread
    for axx, title in ((a, "Fig. 10: dual-trapezoid pressure"), (b, "Fig. 13: CG position")):
        axx.plot(kmh, kin, "k--", lw=1, label="no slip: u / B")
        axx.set_xlabel("forward speed (km/h)")
        axx.set_ylabel("yaw-velocity gain omega / (Delta u/u) (1/s)")
        axx.set_title(title + f", Delta u/u = {DELTA}")
        axx.grid(True, alpha=0.3)
        axx.legend(fontsize=8)
    labels = [r[0] for r in rows]
    x = np.arange(len(rows))
    c.bar(x - 0.2, [r[1] for r in rows], 0.4, label="Tang et al. 2017")
    c.bar(x + 0.2, [r[2] for r in rows], 0.4, label="trackopt transient model")
    c.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    c.set_ylabel("under-steer parameter at 55 km/h (deg/g)")
    c.set_title("Tang et al. 2017, eq. 27")
    c.grid(True, axis="y", alpha=0.3)
    c.legend(fontsize=8)
    save(fig, args.out)
    print(f"{'case':36} {'paper':>7} {'ours':>7} {'error':>8}")
    for name, paper, ours in rows:
        print(f"{name:36} {paper:7.2f} {ours:7.2f} {100 * (ours - paper) / paper:+7.1f}%")
    print(f"figure written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
