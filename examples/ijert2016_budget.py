"""The scale-model ATV study (IJERT, 2016), §III.A: the tractive-effort
budget of the 4 kg model (preset ``scale_atv``): rolling resistance on sand (C_r = 0.2), a 10 deg
grade, and accelerating to the 0.2 m/s top speed in 1 s; total 15.46 N, traction coefficient
about 0.39-0.4.

The paper writes the terms in kilogram-force; ``trackopt.tractive_effort_budget`` returns
newtons, so the table divides by g = 9.81 m/s^2 to compare. The paper rounds sin(10 deg) to
0.1736; we use the exact sine (a 0.03 % difference in the grade term).

Run:  python examples/ijert2016_budget.py --out DIR
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import trackopt
from trackopt.constants import GRAVITY
from trackopt.plots.papers import plot_budget

#: IJERT (2016), §III.A as printed: kgf, except the total force (N) and the coefficient (-)
PAPER = dict(rolling=0.8, grade=0.6944, acceleration=0.0815, total_kgf=1.5759, total_N=15.4595,
             coefficient=0.39)
ROLLING_COEFFICIENT = 0.2          # C_r for sand (IJERT 2016: "0.2 (sand)")
SLOPE_DEG = 10.0                    # maximum incline
ACCEL_TIME = 1.0                    # s, desired acceleration time T_a


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=".", help="directory for the figure (default: .)")
    ap.add_argument("--quick", action="store_true", help="accepted for symmetry with the others")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    atv = trackopt.vehicles["scale_atv"]
    b = trackopt.tractive_effort_budget(atv.mass, ROLLING_COEFFICIENT, math.radians(SLOPE_DEG),
                                        atv.max_speed, ACCEL_TIME)
    b = {k: float(v) for k, v in b.items()}
    # (term, unit, ours, paper, absolute tolerance, why that tolerance)
    rows = [
        ("rolling resistance RR", "kgf", b["rolling"] / GRAVITY, PAPER["rolling"], 1e-4, "printed digits"),
        ("grade resistance GR", "kgf", b["grade"] / GRAVITY, PAPER["grade"], 3e-4,
         "paper rounds sin(10 deg) to 0.1736"),
        ("acceleration force FA", "kgf", b["acceleration"] / GRAVITY, PAPER["acceleration"], 1e-4,
         "printed digits"),
        ("total tractive force", "kgf", b["total"] / GRAVITY, PAPER["total_kgf"], 3e-4, "as GR"),
        ("total tractive force", "N", b["total"], PAPER["total_N"], 3e-3, "as GR"),
        ("traction coefficient total / W", "-", b["coefficient"], PAPER["coefficient"], 0.01,
         "paper: 0.39~0.4"),
    ]
    print(f"IJERT 2016, §III.A tractive-effort budget: scale_atv (m = {atv.mass:g} kg, "
          f"W = {atv.weight:.2f} N), C_r = {ROLLING_COEFFICIENT}, slope {SLOPE_DEG:g} deg, "
          f"V_max = {atv.max_speed:g} m/s in T_a = {ACCEL_TIME:g} s")
    print(f"{'term':32s} {'unit':4s} {'trackopt':>10s} {'paper':>10s} {'diff':>10s}  holds (tolerance)")
    all_ok = True
    for name, unit, ours, paper, tol, why in rows:
        ok = abs(ours - paper) <= tol
        all_ok &= ok
        print(f"{name:32s} {unit:4s} {ours:10.4f} {paper:10.4f} {ours - paper:10.1e}  "
              f"{'yes' if ok else 'NO'} (|diff| <= {tol:g}: {why})")
    path = os.path.join(args.out, "ijert2016_budget.png")
    plot_budget(["rolling RR", "grade GR", "accel. FA", "total"],
                [b["rolling"] / GRAVITY, b["grade"] / GRAVITY, b["acceleration"] / GRAVITY,
                 b["total"] / GRAVITY],
                [PAPER["rolling"], PAPER["grade"], PAPER["acceleration"], PAPER["total_kgf"]],
                unit="kgf", path=path,
                title="IJERT (2016), §III.A: tractive-effort budget of the 4 kg scale ATV\n"
                      f"(sand C_r = 0.2, 10 deg grade, 0.2 m/s in 1 s); coefficient "
                      f"{b['coefficient']:.3f} (paper 0.39-0.4)")
    print("wrote", path)
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
