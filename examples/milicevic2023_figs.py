"""Milićević & Blagojević (2023) Figs. 7-10: track forces over a 360-degree turn on
0-30 degree slopes, at 20 degrees against Fmax and flat ground, and against turning radius.

Milićević & Blagojević (2023) give no vehicle table. We use the ``tang2017`` preset (Tang et al.
2017, Table 1: a 20 t high-speed tracked vehicle, the class the paper is about) on ``dry_sand``
(Al-Milli et al. 2007, Table 3: firm ground - no sinkage - with a motion-resistance coefficient
0.0765), turning left at V = 2 m/s on R = 10 m, well below the free turning radius R0 (~88 m
here), as the paper's §6 says ("the turning radius is constant and smaller than the free turning radius R0"). Lateral
resistance: Milićević & Blagojević (2023), eq. 19 (mu_max = tan(phi), a = 0.85).

Headings: psi from the uphill fall line, counter-clockwise (docs/conventions.md); the vehicle starts its
left turn climbing straight up (psi = 0), as in Milićević & Blagojević (2023), Fig. 5.

Run:  python examples/milicevic2023_figs.py --out DIR   (add --quick for a coarse grid)
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

import trackopt
from trackopt.plots.forces import plot_forces
from trackopt.plots.papers import plot_family

VEHICLE, SOIL = "tang2017", "dry_sand"
SPEED, RADIUS = 2.0, 10.0
SLOPES_DEG = (0, 5, 10, 15, 20, 25, 30)


def ranges_deg(psi_deg, mask):
    """Contiguous heading ranges (deg, on a circle) where ``mask`` holds, as (from, to) pairs."""
    psi_deg, mask = np.asarray(psi_deg), np.asarray(mask, bool)
    if mask.all():
        return [(psi_deg[0], psi_deg[-1])]
    start = int(np.argmin(mask))            # a False point: runs cannot wrap past it
    idx = np.roll(np.arange(mask.size), -start)
    runs, cur = [], None
    for i in idx:
        if mask[i] and cur is None:
            cur = [i, i]
        elif mask[i]:
            cur[1] = i
        elif cur is not None:
            runs.append(cur)
            cur = None
    if cur is not None:
        runs.append(cur)
    return [(float(psi_deg[a]), float(psi_deg[b])) for a, b in runs]


def fmt_ranges(rs):
    return ", ".join(f"[{a:.0f}, {b:.0f}]" for a, b in rs) if rs else "none"


def free_turning_radius(vehicle, soil, speed):
    """Flat-ground radius R0 at which the inner track force is zero (bisection on log R), m."""
    def inner(R):
        r = trackopt.steady_state(vehicle, soil, slope=0.0, heading=0.0, speed=speed,
                                  curvature=1.0 / R)
        return float(r.inner_outer("F")[0])
    lo, hi = 5.0, 2000.0
    if not (inner(lo) < 0 < inner(hi)):
        return math.nan
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if inner(mid) < 0 else (lo, mid)
    return math.sqrt(lo * hi)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=".", help="directory for the figures (default: .)")
    ap.add_argument("--quick", action="store_true", help="coarse grids (for tests)")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    vehicle, soil = trackopt.vehicles[VEHICLE], trackopt.soils[SOIL]
    step = 5.0 if args.quick else 1.0
    psi_deg = np.arange(0.0, 360.0 + step / 2, step)
    psi = np.radians(psi_deg)
    alpha = np.radians(np.asarray(SLOPES_DEG, float))[:, None]
    res = trackopt.steady_state(vehicle, soil, slope=alpha, heading=psi[None, :], speed=SPEED,
                                curvature=1.0 / RADIUS)
    Fi, Fo = res.inner_outer("F")
    fmi, fmo = res.inner_outer("Fmax")
    case = (f"{VEHICLE} on {SOIL}, V = {SPEED:g} m/s, R = {RADIUS:g} m (left turn), "
            "mu from Milićević & Blagojević (2023), eq. 19")

    files = []
    for name, F, which in (("fig7_inner_track.png", Fi, "Inner"), ("fig8_outer_track.png", Fo, "Outer")):
        path = os.path.join(args.out, f"milicevic2023_{name}")
        plot_family(psi_deg, {f"alpha = {a} deg": F[k] / 1e3 for k, a in enumerate(SLOPES_DEG)},
                    xlabel="heading psi from uphill (deg)", ylabel=f"{which.lower()} track force (kN)",
                    title=f"Milićević & Blagojević (2023), Fig. {7 if which == 'Inner' else 8}: {which} track force "
                          f"during a 360-degree turn on a slope\n{case}",
                    shade=(100, 250, "Milićević & Blagojević 2023: both tracks brake at 30 deg"), path=path)
        files.append(path)

    # Fig. 9: 20 degrees vs Fmax and flat ground
    sub = trackopt.steady_state(vehicle, soil, slope=math.radians(20), heading=psi, speed=SPEED,
                                curvature=1.0 / RADIUS)
    flat = trackopt.steady_state(vehicle, soil, slope=0.0, heading=psi, speed=SPEED,
                                 curvature=1.0 / RADIUS)
    path = os.path.join(args.out, "milicevic2023_fig9_20deg_vs_fmax.png")
    plot_forces(psi_deg, sub, sweep="heading", flat=flat, path=path,
                title=f"Milićević & Blagojević (2023), Fig. 9: forces at alpha = 20 deg vs Fmax and "
                      f"flat ground\n{case}")
    files.append(path)

    # Fig. 10: flat ground, forces vs radius; inner track brakes below R0
    R0 = free_turning_radius(vehicle, soil, SPEED)
    radii = np.geomspace(3.0, 300.0, 30 if args.quick else 120)
    rad = trackopt.steady_state(vehicle, soil, slope=0.0, heading=0.0, speed=SPEED,
                                curvature=1.0 / radii)
    fig = plot_forces(radii, rad, sweep="radius",
                      title=f"Milićević & Blagojević (2023), Fig. 10: track forces vs turning radius, "
                            f"flat firm ground\n"
                            f"{VEHICLE} on {SOIL}, V = {SPEED:g} m/s; free turning radius R0 = {R0:.1f} m")
    fig.axes[0].axvline(R0, color="k", ls=":", lw=1.2, label=f"R0 = {R0:.1f} m")
    fig.axes[0].legend(fontsize=8)
    path = os.path.join(args.out, "milicevic2023_fig10_vs_radius.png")
    fig.savefig(path, dpi=120)
    files.append(path)

    # ---- the paper's descriptions (Milićević & Blagojević 2023, §6) vs ours ----
    rows = []
    k30 = SLOPES_DEG.index(30)
    both = ranges_deg(psi_deg, (Fi[k30] < 0) & (Fo[k30] < 0))
    ok = len(both) == 1 and abs(both[0][0] - 100) <= 15 and abs(both[0][1] - 250) <= 15
    rows.append(("alpha = 30 deg: both tracks brake for psi in", "[100, 250]", fmt_ranges(both),
                 ok, "ends within 15 deg"))
    for a in (25, 30):
        k = SLOPES_DEG.index(a)
        pos = ranges_deg(psi_deg, Fi[k] > 0)
        window = (psi_deg <= 70) | (psi_deg >= 290)
        ok = bool(np.all(Fi[k][window] > 0))
        rows.append((f"alpha = {a} deg: inner track positive for psi in", "[-70, 70] = [290, 70]",
                     fmt_ranges(pos), ok, "positive on all of [-70, 70]"))
    for a in (0, 5, 10):
        k = SLOPES_DEG.index(a)
        ok = bool(np.all(Fi[k] < 0))
        rows.append((f"alpha = {a} deg: inner track force negative for every psi", "yes",
                     "yes" if ok else f"no (max {Fi[k].max() / 1e3:.1f} kN)", ok, "all headings"))
    slip20 = ranges_deg(psi_deg, (sub.traction_margin_left < 0) | (sub.traction_margin_right < 0))
    rows.append(("alpha = 20 deg: a track can slip (|F| > Fmax)", "possible", fmt_ranges(slip20),
                 bool(slip20), "some heading"))
    # "with an increase in the slope angle, turning becomes impossible": the worst traction margin
    # over the turn falls with the slope (the paper says nothing of 10 deg itself; ours is marginal)
    worst = [min(res.traction_margin_left[SLOPES_DEG.index(a)].min(),
                 res.traction_margin_right[SLOPES_DEG.index(a)].min()) for a in SLOPES_DEG]
    rows.append(("worst traction margin falls as the slope rises", "(turning becomes impossible)",
                 ", ".join(f"{a}: {m:.3f}" for a, m in zip(SLOPES_DEG, worst)),
                 bool(np.all(np.diff(worst) < 0)), "monotone in slope"))
    down = Fo[k30][np.abs(psi_deg - 180) <= 10].min()
    rows.append(("alpha = 30 deg: outer force lowest near psi = 180, negative", "yes",
                 f"psi(min F_o) = {psi_deg[np.argmin(Fo[k30])]:.0f} deg, {down / 1e3:.1f} kN",
                 bool(abs(psi_deg[np.argmin(Fo[k30])] - 180) <= 40 and down < 0), "within 40 deg"))
    inner_flat_R = rad.inner_outer("F")[0]
    ok = bool(np.all(inner_flat_R[radii < R0 * 0.99] < 0) and np.all(inner_flat_R[radii > R0 * 1.01] > 0))
    rows.append(("flat ground: inner track brakes for R < R0", "yes", f"R0 = {R0:.1f} m", ok,
                 "sign change at R0 only"))
    Fo_R = rad.inner_outer("F")[1]
    ok = bool(np.all(np.diff(Fo_R[radii > 6]) < 0))
    rows.append(("flat ground: outer force grows as R shrinks", "yes",
                 f"{Fo_R[-1] / 1e3:.1f} kN at {radii[-1]:.0f} m -> {Fo_R[0] / 1e3:.1f} kN at "
                 f"{radii[0]:.0f} m", ok, "monotone for R > 6 m"))

    print(f"Milićević & Blagojević 2023, Figs. 7-10 with {case}")
    print(f"{'claim (Milićević & Blagojević 2023, §6)':62s} | {'paper':22s} | {'trackopt':34s} | "
          f"holds ({'tolerance'})")
    for claim, paper, ours, ok, tol in rows:
        print(f"{claim:62s} | {paper:22s} | {ours:34s} | {'yes' if ok else 'NO'} ({tol})")
    for f in files:
        print("wrote", f)
    return 0 if all(r[3] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
