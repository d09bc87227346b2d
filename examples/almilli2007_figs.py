"""Al-Milli, Althoefer & Seneviratne (2007) Figs. 6-7: the lateral coefficient mu_t from Wong's
general theory against turning radius at 0.0447-6.25 m/s, and the outer/inner thrusts (eqs. 9-10
with that mu_t) with the maximum tractive effort Fmax, for the Kar vehicle (Table 1, preset
``kar``) on dry sand (Table 3, preset ``dry_sand``: c = 1.04 kPa, phi = 28 deg, K = 2.5 cm,
track-ground friction mu = 0.4, mu_r = 0.0765).

mu_t comes from ``trackopt.WongLateral`` (shear mu sigma (1 - exp(-j/K)) as eqs. 17-24 print it,
moments about O1/O2 as eq. 29 prints it). The paper's comparison curve "KAR [2]" is Crosheck's
empirical formula, whose constants E1-E3 the paper does not give; we draw Milicevic & Blagojevic's
empirical law (eq. 19, a = 0.85, mu_max = tan(phi) + 2 A c / G = 0.550, the lateral capacity of
both patches per unit weight; tan(phi) alone is 0.532) instead, and say so in the legend. Curves
stop where the theory has no steady solution (the turn centre would leave the patch): the paper
reports that its solver failed to converge there too ("at high vehicle velocities").

Run:  python examples/almilli2007_figs.py --out DIR   (add --quick for a coarse grid)
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import trackopt
from trackopt.models.lateral import lateral_resistance_coefficient
from trackopt.plots.papers import plot_family, plot_pairs_vs_radius

SPEEDS = (0.0447, 2.235, 4.47, 6.25)       # m/s, Figs. 6-7
FMAX_PAPER = 48.6e3                         # N per track, read off Fig. 7


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=".", help="directory for the figures (default: .)")
    ap.add_argument("--quick", action="store_true", help="coarse grids (for tests)")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    kar, sand = trackopt.vehicles["kar"], trackopt.soils["dry_sand"]
    n = 16 if args.quick else 48
    radii = np.geomspace(1.5, 100.0, n)
    wong = trackopt.WongLateral.build(kar, sand, speeds=SPEEDS + (0.0, 8.0),
                                      radii=np.geomspace(2e4, 1.5, 24 if args.quick else 44))

    # Fig. 6: mu_t(R) per speed, from the interpolant, masked beyond the last steady solution
    feas = wong.feasible_grid
    k_grid = np.asarray(wong.curvatures)
    r_min = {}
    mu_curves = {}
    for v in SPEEDS:
        i = wong.speeds.index(v)
        r_min[v] = 1.0 / k_grid[feas[i]].max()
        mu = wong.mu(v, 1.0 / radii)
        mu_curves[f"V = {v:g} m/s (general theory)"] = np.where(radii >= r_min[v], mu, np.nan)
    emp = lateral_resistance_coefficient(sand.lateral_coefficient_max(kar), sand.a_e, kar.tread, 1.0 / radii)
    mu_curves["Milicevic & Blagojevic (2023) eq. 19 (empirical; Kar's Crosheck fit not "
              "given)"] = emp
    path6 = os.path.join(args.out, "almilli2007_fig6_mu_t.png")
    plot_family(radii, mu_curves, xlabel="turning radius R (m)", ylabel="mu_t", logx=True,
                title="Al-Milli et al. (2007) Fig. 6: lateral coefficient of resistance vs "
                      "turning radius\n"
                      "kar on dry_sand (K = 2.5 cm, c = 1.04 kPa, phi = 28 deg, mu = 0.4); "
                      "Wong's general theory",
                styles={list(mu_curves)[-1]: dict(color="k", ls="--")}, path=path6)

    # Fig. 7: thrusts (eqs. 9-10 with mu_t) and Fmax
    res = trackopt.steady_state(kar, sand, slope=0.0, heading=0.0,
                                speed=np.asarray(SPEEDS)[:, None], curvature=1.0 / radii[None, :],
                                lateral=wong)
    pairs = {}
    for a, v in enumerate(SPEEDS):
        ok = radii >= r_min[v]
        pairs[f"{v:g} m/s"] = (np.where(ok, res.F_right[a], np.nan), np.where(ok, res.F_left[a], np.nan))
    straight = trackopt.steady_state(kar, sand, slope=0.0, heading=0.0, speed=0.0447, curvature=0.0)
    fmax = float(straight.Fmax_left)
    path7 = os.path.join(args.out, "almilli2007_fig7_thrusts.png")
    plot_pairs_vs_radius(radii, pairs, fmax=(fmax, f"+-Fmax = {fmax / 1e3:.1f} kN (straight)"),
                         title="Al-Milli et al. (2007) Fig. 7: outer (F_o) and inner (F_i) thrusts "
                               "vs turning radius\n"
                               "kar on dry_sand, eqs. 9-10 with mu_t from the general theory",
                         path=path7)

    # ---- numbers beside the paper ----
    print("Al-Milli et al. (2007) Figs. 6-7: kar on dry_sand, mu_t from Wong's general theory "
          f"(shear={wong.shear}, moment={wong.moment})")
    print(f"Fmax per track, straight: paper ~{FMAX_PAPER / 1e3:.1f} kN | trackopt {fmax / 1e3:.2f} kN | "
          f"holds: {'yes' if abs(fmax - FMAX_PAPER) < 0.05e3 else 'NO'} (within 0.05 kN)")
    show = [3.0, 5.0, 10.0, 15.0, 20.0, 50.0, 100.0]
    print("mu_t (direct solve; '-' = no steady solution):")
    print("  V (m/s) | " + " | ".join(f"R={R:g} m" for R in show) + " | smallest steady R (m)")
    table = {}
    for v in SPEEDS:
        cells = []
        for R in show:
            t = wong.solve(v, 1.0 / R)
            table[v, R] = t.mu_t if t.converged else None
            cells.append(f"{t.mu_t:7.3f}" if t.converged else "      -")
        print(f"  {v:7.4g} | " + " | ".join(cells) + f" | {r_min[v]:.1f}")
    print("  eq. 19  | " + " | ".join(
        f"{float(lateral_resistance_coefficient(sand.lateral_coefficient_max(kar), sand.a_e, kar.tread, 1 / R)):7.3f}"
        for R in show))
    rows = []
    m15 = [table[v, 15.0] for v in SPEEDS]
    ok = all(m is not None for m in m15) and all(b > a for a, b in zip(m15, m15[1:]))
    rows.append(("mu_t depends on speed (Fig. 6): at R = 15 m it rises with V",
                 " < ".join(f"{m:.3f}" for m in m15 if m is not None), ok))
    vals = [m for m in table.values() if m is not None]
    ok = 0.1 <= min(vals) and max(vals) <= 0.8
    rows.append(("mu_t inside Fig. 6's axis range [0.1, 0.8] for R = 3-100 m",
                 f"[{min(vals):.3f}, {max(vals):.3f}]", ok))
    ok = all(r_min[a] <= r_min[b] for a, b in zip(SPEEDS, SPEEDS[1:])) and r_min[SPEEDS[-1]] > 5
    rows.append(("no steady solution for tight turns at high speed (paper: poor convergence)",
                 ", ".join(f"R >= {r_min[v]:.1f} m at {v:g}" for v in SPEEDS), ok))
    j = int(np.argmin(np.abs(radii - 20.0)))
    diff = [res.F_right[a, j] - res.F_left[a, j] for a in range(len(SPEEDS))]
    ok = diff[-1] > diff[0]
    rows.append(("thrust difference F_o - F_i does not shrink with speed (R = 20 m)",
                 " -> ".join(f"{d / 1e3:.1f}" for d in diff) + " kN", ok))
    lo = res.F_left[0][radii <= 20.0]
    ok = bool(np.all(lo < 0))
    rows.append(("inner track brakes (F_i < 0) in tight turns, V = 0.0447 m/s, R <= 20 m",
                 f"max F_i = {lo.max() / 1e3:.1f} kN", ok))
    for claim, ours, ok in rows:
        print(f"{claim:78s} | {ours:44s} | holds: {'yes' if ok else 'NO'}")
    print("wrote", path6)
    print("wrote", path7)
    return 0 if all(r[2] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
