"""Baladi & Rohani (1981): the armored personnel carrier on New Ground clay.

Left: turning radius against steering ratio, the Table 3 windows (measured; the garbled steering
ratios drawn with their admissible range), the transient model's prediction at each window's
measured steering ratio and speed, with isotropic Coulomb shear and with the lateral bulldozing
of the sunk tracks (``SideBulldozing``), model curves at fixed speeds, and the no-slip kinematic
radius (B/2)(e+1)/(e-1) (Fig. 7). Middle and right: a sprocket-speed history in the spirit of
test 107 (Fig. 13: accelerate, then hold an outer/inner ratio) and the CG trajectory it produces
(Fig. 17).

The soil is the ``new_ground_clay`` preset: Table 2 with G normalised as AGIL does (times 4 in / L)
and K = 29 mm. The side-bulldozing model needs the rut depth z, which the report does not give:
z = 8 cm is ONE value fitted to all six windows together (every z in about 7.3-8.8 cm brings all
six within 25 %), not a prediction. The tables printed:

1. the six windows: measured radius, the model's with and without side bulldozing, the errors,
   the steering ratio at which each model would reproduce the measured radius ("e fit", Coulomb /
   with bulldozing), and a verdict against the 25 % target;
2. the steering-ratio sensitivity of the windows whose ratio is illegible in the OCR (107, 108,
   109b): the model's radius error over each window's admissible range of e, which shows how much
   of their error is the reconstructed datum rather than the model;
3. the claims (radius falls with e; the model is closer than the kinematic radius; the
   test-107-like run settles on a circle near the measured one), each with holds / does not hold.

    python examples/baladi1981_field_data.py --out baladi1981_field_data.png
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import trackopt
from trackopt.models.lateral import SideBulldozing
from trackopt.models.steady_turn import kinematic_radius, baladi1981_windows, steady_turn
from trackopt.plots._fig import new_figure, save
from trackopt.simulation import simulate

FT, MPH = 0.3048, 0.44704
#: Rut depth of the side-bulldozing model, m: fitted once to all six windows (see the docstring).
SINKAGE = 0.08
#: Target of the radius error, fraction.
TARGET = 0.25
#: Steering ratios tried for the windows whose ratio is illegible.
E_SWEEP = {"107": (1.05, 1.06, 1.07, 1.08, 1.09, 1.10), "108": (1.26, 1.32, 1.40, 1.50, 1.57),
           "109b": (1.07, 1.08, 1.10, 1.12)}


def verdict(ok):
    return "holds" if ok else "does not hold"


def ratio_for_radius(veh, soil, speed, radius, e0):
    """The steering ratio at which the model turns on ``radius`` (m) at ``speed`` (m/s): secant
    iteration on log R(e) from the window's ratio ``e0``; nan if it does not converge."""
    def f(e):
        r = steady_turn(veh, soil, speed=speed, steering_ratio=e)
        return np.log(r.radius / radius) if r.ok and r.radius > 0 else np.nan
    a, b = e0, 1.0 + 1.1 * (e0 - 1.0)
    fa, fb = f(a), f(b)
    for _ in range(10):
        if not (np.isfinite(fa) and np.isfinite(fb)) or fb == fa:
            return np.nan
        if abs(fb) < 1e-3:
            return b
        a, fa, b = b, fb, float(np.clip(b - fb * (b - a) / (fb - fa), 1.001, 3.0))
        fb = f(b)
    return np.nan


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

    bull = SideBulldozing(SINKAGE).soil_for(veh, soil)
    print(f"Table 3 windows: transient model, Coulomb shear vs + side bulldozing (z = {SINKAGE * 100:.0f} cm, "
          f"lateral capacity x{SideBulldozing(SINKAGE).capacity_ratio(veh, soil):.2f})")
    print(f"{'test':5} {'e':>5} {'mph':>6} {'R meas ft':>9} {'Coulomb':>8} {'err':>6} "
          f"{'+bulld.':>8} {'err':>6} {'R kin':>6} {'err':>6} {'e fit C/b':>11}  within 25 %?")
    errors, closer = {}, []
    for w in baladi1981_windows():
        r = steady_turn(veh, soil, speed=w["speed"], steering_ratio=w["steering_ratio"])
        rb = steady_turn(veh, bull, speed=w["speed"], steering_ratio=w["steering_ratio"])
        kin = kinematic_radius(veh.tread, w["steering_ratio"])
        meas = w["radius"]
        e0, eb = (r.radius - meas) / meas, (rb.radius - meas) / meas
        errors[w["test"]] = (e0, eb)
        closer.append(abs(r.radius - meas) < abs(kin - meas))
        note = " (e reconstructed)" if w["steering_ratio_uncertain"] else ""
        fit0 = ratio_for_radius(veh, soil, w["speed"], meas, w["steering_ratio"])
        fitb = ratio_for_radius(veh, bull, w["speed"], meas, w["steering_ratio"])
        print(f"{w['test']:5} {w['steering_ratio']:5.2f} {w['speed'] / MPH:6.2f} {meas / FT:9.1f} "
              f"{r.radius / FT:8.1f} {100 * e0:+5.0f}% {rb.radius / FT:8.1f} {100 * eb:+5.0f}% "
              f"{kin / FT:6.1f} {100 * (kin - meas) / meas:+5.0f}% {fit0:5.3f}/{fitb:5.3f}  "
              f"Coulomb {'yes' if abs(e0) <= TARGET else 'no'}, "
              f"bulldozing {'yes' if abs(eb) <= TARGET else 'no'}{note}"
              f"{'' if r.ok and rb.ok else ' FAILED: ' + r.message + rb.message}")
        e = w["steering_ratio"]
        xerr = [[e - w["steering_ratio_low"]], [w["steering_ratio_high"] - e]]
        a.errorbar([e], [meas / FT], xerr=xerr, fmt="ks", ms=6, capsize=3,
                   mfc="white" if w["steering_ratio_uncertain"] else "k")
        a.plot([e], [r.radius / FT], "C3o", ms=6)
        a.plot([e], [rb.radius / FT], "C1^", ms=6)
        a.annotate(w["test"], (e, meas / FT), textcoords="offset points", xytext=(5, 4), fontsize=8)
    worst0 = max(abs(v[0]) for v in errors.values())
    worstb = max(abs(v[1]) for v in errors.values())

    print("\nSteering-ratio sensitivity of the windows whose ratio is illegible (radius error, "
          "Coulomb / + bulldozing):")
    for name, es_ in E_SWEEP.items():
        w = next(x for x in baladi1981_windows() if x["test"] == name)
        cells = []
        for e in es_:
            r = steady_turn(veh, soil, speed=w["speed"], steering_ratio=e)
            rb = steady_turn(veh, bull, speed=w["speed"], steering_ratio=e)
            cells.append(f"e={e:.2f}: {100 * (r.radius - w['radius']) / w['radius']:+4.0f}/"
                         f"{100 * (rb.radius - w['radius']) / w['radius']:+4.0f}%")
        print(f"  {name:5} (admissible {w['steering_ratio_low']:.3f}-{w['steering_ratio_high']:.2f}): "
              + ", ".join(cells))

    es = np.linspace(1.03, 1.65, 9 if args.quick else 25)
    for sp, col in ((5.0, "C0"), (8.0, "C2")):
        rr = [steady_turn(veh, soil, speed=sp, steering_ratio=e) for e in es]
        a.plot(es, [x.radius / FT if x.ok else np.nan for x in rr], "-", color=col, lw=1,
               label=f"model at {sp / MPH:.0f} mph")
    a.plot(es, kinematic_radius(veh.tread, es) / FT, "k--", lw=1, label="no-slip kinematic")
    a.plot([], [], "ks", label="Table 3 (open: e reconstructed)")
    a.plot([], [], "C3o", label="model at the window's e and speed (Coulomb)")
    a.plot([], [], "C1^", label=f"model + side bulldozing, z = {SINKAGE * 100:.0f} cm")
    a.set_xlabel("steering ratio e (outer / inner track speed)")
    a.set_ylabel("turning radius (ft)")
    a.set_ylim(0, 220)
    a.set_title("Baladi & Rohani (1981) Fig. 7 / Table 3")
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
    print(f"\ntest-107-like run: {sim.status}, final speed {sim.speed[-1] / MPH:.1f} mph, radius "
          f"{sim.radius[-1] / FT:.0f} ft, lateral acceleration {sim.outputs['a_y'][-1] / 9.81:.3f} g, "
          f"power {sim.power[-1] / 745.7:.0f} hp; simulated {t[-1]:.0f} s in {sim.wall_time:.2f} s")
    falls = [steady_turn(veh, soil, speed=5.0, steering_ratio=e).radius for e in np.linspace(1.05, 1.6, 6)]
    w107 = next(x for x in baladi1981_windows() if x["test"] == "107")
    e107 = (sim.radius[-1] - w107["radius"]) / w107["radius"]
    print("\nClaims:")
    print(f"  every window's radius within 25 % (Coulomb shear): {verdict(worst0 <= TARGET)} "
          f"(worst {100 * worst0:.0f} %)")
    print(f"  every window's radius within 25 % (+ side bulldozing, z fitted once): "
          f"{verdict(worstb <= TARGET)} (worst {100 * worstb:.0f} %)")
    print(f"  the model is closer to the measured radius than the kinematic radius, every window: "
          f"{verdict(all(closer))} ({sum(closer)} of {len(closer)})")
    print(f"  the radius falls as the steering ratio rises (Fig. 7, 5 m/s, e = 1.05-1.6): "
          f"{verdict(bool(np.all(np.diff(falls) < 0)))} ({falls[0] / FT:.0f} -> {falls[-1] / FT:.0f} ft)")
    print(f"  a test-107-like history settles on a circle within 25 % of window 107's radius (Fig. 17): "
          f"{verdict(sim.status == 'ok' and abs(e107) <= TARGET)} ({sim.radius[-1] / FT:.0f} vs "
          f"{w107['radius'] / FT:.0f} ft, {100 * e107:+.0f} %; the history is a stand-in, not the record)")
    print(f"figure written to {args.out}")
    return 0 if sim.status == "ok" else 1


if __name__ == "__main__":
    raise SystemExit(main())
