"""Tang et al. (2017) §5: under-steer parameter (eq. 27) and yaw-velocity gain against speed for
the Table 1 vehicle on the Table 2 sand, beside the paper's values, with a verdict for each claim.

Draws Fig. 10 (dual-trapezoid pressure, eq. 26 as printed: s = 1 + k L (|x| - L/4), k = -0.4 ...
0.2 1/m^2) and Fig. 13 (CG position l_x = 0, 0.2, 0.4 m rearward) as yaw-velocity gain
omega / (Delta u/u) against speed at Delta u/u = 0.05, and the under-steer parameters at 55 km/h
against the paper's.

Eq. 26 as printed admits |k| <= 4/L^2 = 0.197 1/m^2 only (non-negative pressure); the paper's
k = -0.4, -0.2 and +0.2 lie outside it (s = -1.03 at the ends for -0.4, -0.017 at the ends or the
middle for -/+0.2), so they run with ``allow_negative`` (the printed formula evaluated anyway, as
the paper must have done; see ``trackopt.models.pressure.DualTrapezoid``).

    python examples/tang2017_understeer.py --out tang2017_understeer.png [--quick]
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import trackopt
from trackopt.models.steady_turn import understeer_parameter, yaw_velocity_gain
from trackopt.plots._fig import new_figure, save

#: Tang et al. (2017) §5.2: under-steer parameter (deg/g) at 55 km/h for the dual trapezoid k (1/m^2).
PAPER_DUAL = {-0.4: 4.1, -0.2: 5.57, 0.0: 9.23, 0.2: 11.38}
#: §5.3: for the CG l_x (m) rearward of the track centre, uniform pressure.
PAPER_LX = {0.0: 9.23, 0.2: 7.5}
DELTA = 0.05
#: Tolerance of a value claim, fraction.
TOL = 0.05


def pressure_spec(k):
    return "uniform" if k == 0 else f"dual:{k}:allow_negative"


def verdict(ok):
    return "holds" if ok else "does not hold"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="tang2017_understeer.png",
                    help="figure file, or an existing directory to write tang2017_understeer.png into")
    ap.add_argument("--quick", action="store_true", help="fewer speeds (for tests)")
    args = ap.parse_args(argv)
    if os.path.isdir(args.out):
        args.out = os.path.join(args.out, "tang2017_understeer.png")
    veh, soil = trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"]
    kmh = np.linspace(40, 70, 7 if args.quick else 13)
    speeds = kmh / 3.6
    v55 = 55 / 3.6

    fig, ax = new_figure(1, 3, figsize=(15, 4.6))
    a, b, c = ax[0]
    rows, gains = [], {}
    for k, paper in PAPER_DUAL.items():
        g = yaw_velocity_gain(veh, soil, speeds=speeds, speed_difference_ratio=DELTA,
                              pressure=pressure_spec(k))
        gains[k] = g
        a.plot(kmh, g, "o-", ms=3, label=f"k = {k:+.1f} 1/m^2")
        ours = understeer_parameter(veh, soil, speed=v55, speed_difference_ratio=DELTA,
                                    pressure=pressure_spec(k))
        rows.append((f"dual trapezoid k = {k:+.1f} 1/m^2", paper, ours))
    lx_kappa = {}
    for lx in (0.0, 0.2, 0.4):
        v = veh.replace(cg_offset=-lx)   # Tang's l_x is positive rearward (eq. 13)
        g = yaw_velocity_gain(v, soil, speeds=speeds, speed_difference_ratio=DELTA, pressure="uniform")
        b.plot(kmh, g, "o-", ms=3, label=f"l_x = {lx:.1f} m (CG behind centre)")
        lx_kappa[lx] = understeer_parameter(v, soil, speed=v55, speed_difference_ratio=DELTA,
                                            pressure="uniform")
        if lx in PAPER_LX and lx != 0.0:
            rows.append((f"uniform, l_x = {lx:.1f} m rearward", PAPER_LX[lx], lx_kappa[lx]))
    kin = speeds / veh.tread
    for axx, title in ((a, "Fig. 10: dual trapezoid (eq. 26 as printed)"), (b, "Fig. 13: CG position")):
        axx.plot(kmh, kin, "k--", lw=1, label="no slip: u / B")
        axx.set_xlabel("forward speed (km/h)")
        axx.set_ylabel("yaw-velocity gain omega / (Delta u/u) (1/s)")
        axx.set_title(title + f", Delta u/u = {DELTA}")
        axx.grid(True, alpha=0.3)
        axx.legend(fontsize=8)
    labels = [r[0] for r in rows]
    x = np.arange(len(rows))
    c.bar(x - 0.2, [r[1] for r in rows], 0.4, label="Tang et al. (2017)")
    c.bar(x + 0.2, [r[2] for r in rows], 0.4, label="trackopt transient model")
    c.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    c.set_ylabel("under-steer parameter at 55 km/h (deg/g)")
    c.set_title("eq. 27")
    c.grid(True, axis="y", alpha=0.3)
    c.legend(fontsize=8)
    save(fig, args.out)

    print(f"Under-steer parameter at 55 km/h, Delta u/u = {DELTA} (deg/g); value claims within "
          f"{100 * TOL:.0f} %:")
    print(f"{'case':36} {'paper':>7} {'ours':>7} {'error':>8}  verdict")
    for name, paper, ours in rows:
        err = (ours - paper) / paper
        print(f"{name:36} {paper:7.2f} {ours:7.2f} {100 * err:+7.1f}%  {verdict(abs(err) <= TOL)}")

    def shape(g):
        """'rising at a falling rate' / 'rising at an increasing rate' / ... over the solved speeds."""
        ok = np.isfinite(g)
        d1, d2 = np.diff(g[ok]), np.diff(g[ok], 2)
        return bool(np.all(d1 > 0)), bool(np.all(d2 < 0)), bool(np.all(d2 > 0)), kmh[ok][-1]

    print("\nClaims (Tang et al. (2017) §5.2-5.3 and conclusions (2), (4)):")
    for k in (-0.2, 0.0, 0.2):
        g = gains[k]
        d2 = np.diff(g, 2)
        ok = bool(g[-1] > g[0] and np.all(d2 < 0))   # concave: rising to (or past) a maximum
        print(f"  k = {k:+.1f}: the gain rises with speed at a falling rate towards a maximum "
              f"(under-steer): {verdict(ok)} ({g[0]:.2f} -> {g[-1]:.2f} 1/s from {kmh[0]:.0f} to "
              f"{kmh[-1]:.0f} km/h; second differences {d2.min():+.3f} .. {d2.max():+.3f} 1/s)")
    i55 = int(np.argmin(np.abs(kmh - 55)))
    mid = [gains[k][i55] for k in (0.2, 0.0, -0.2)]
    print(f"  the gain grows as the load moves to the middle of the track (k = +0.2, 0, -0.2 at "
          f"{kmh[i55]:.0f} km/h): {verdict(bool(np.all(np.diff(mid) > 0)))} "
          f"({' < '.join(f'{m:.2f}' for m in mid)} 1/s)")
    rising, _, accel, last = shape(gains[-0.4])
    print(f"  k = -0.4: the gain rises at an increasing rate (over-steer): {verdict(rising and accel)} "
          f"({gains[-0.4][0]:.2f} -> {np.nanmax(gains[-0.4]):.2f} 1/s; no steady turn above "
          f"{last:.0f} km/h of the speeds tried)")
    ours_k = [r[2] for r in rows[:4]]
    print(f"  the under-steer parameter rises with k: {verdict(bool(np.all(np.diff(ours_k) > 0)))} "
          f"(ours {' / '.join(f'{v:.2f}' for v in ours_k)}; paper 4.1 / 5.57 / 9.23 / 11.38). The "
          f"paper's -0.4 value is positive although it calls that case over-steer; ours is "
          f"{ours_k[0]:.2f}")
    kl = [lx_kappa[lx] for lx in (0.0, 0.2, 0.4)]
    print(f"  the under-steer parameter falls as the CG moves rearward (l_x = 0, 0.2, 0.4 m): "
          f"{verdict(bool(np.all(np.diff(kl) < 0)))} ({' / '.join(f'{v:.2f}' for v in kl)} deg/g)")
    print(f"figure written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
