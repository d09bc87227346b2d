"""``trackopt forces``: track forces, loads, Fmax, slips and powers of the quasi-steady model over
heading (or radius, or speed) for a vehicle and soil preset."""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_number
from . import _bounds
from ._output import write_json


def register(sub):
    p = sub.add_parser(
        "forces", help="quasi-steady track forces over heading / radius / speed",
        description="Evaluate the quasi-steady slope model (docs/physics.md) and print a table of "
                    "left/right track forces, loads, Fmax, slips and sprocket powers.")
    p.add_argument("--vehicle", default="kar", help="vehicle preset (trackopt presets vehicles)")
    p.add_argument("--soil", default="dry_sand", help="soil preset (trackopt presets soils)")
    p.add_argument("--slope-deg", type=float, default=20.0, help="slope inclination, deg [0, 90)")
    p.add_argument("--speed", type=float, default=2.0, help="CG speed, m/s [0, 100]")
    p.add_argument("--radius", type=float, default=10.0,
                   help="turning radius, m (> 0 left turn, < 0 right turn, |R| >= 0.01, inf straight)")
    p.add_argument("--heading-deg", type=float, default=0.0,
                   help="heading from the uphill fall line, deg [-720, 720] (when not swept)")
    p.add_argument("--accel", type=float, default=0.0, help="acceleration along the path, m/s^2 [-100, 100]")
    p.add_argument("--sweep", choices=["heading", "radius", "speed"], default="heading",
                   help="what to sweep (default heading 0..360 deg)")
    p.add_argument("--range", nargs=2, type=float, metavar=("FROM", "TO"),
                   help="sweep range (deg for heading, m for radius, m/s for speed)")
    p.add_argument("--steps", type=int, default=25, help="sweep points (2..10000)")
    p.add_argument("--json", metavar="FILE", help="write the full result as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="FILE", help="draw forces against the sweep with the Fmax band")
    p.set_defaults(run=run)


def _sweep_values(args):
    if not 2 <= args.steps <= 10000:
        raise ValueError(f"--steps = {args.steps} is out of range; accepted range [2, 10000]")
    defaults = {"heading": (0.0, 360.0), "radius": (2.0, 100.0), "speed": (0.0, 10.0)}
    lo, hi = args.range if args.range else defaults[args.sweep]
    if args.sweep == "radius":
        if lo == 0 or hi == 0 or (lo < 0) != (hi < 0):
            raise ValueError(f"--range {lo:g} {hi:g}: a radius sweep needs two non-zero radii of one "
                             "sign (m; negative = right turn)")
        for r in (lo, hi):
            if math.isinf(r):   # geomspace to inf gave NaN radii
                raise ValueError(f"--range {lo:g} {hi:g}: a radius sweep needs finite radii (m); "
                                 "straight driving is --radius inf with another sweep")
            _bounds.radius("--range", r)
        return np.sign(lo) * np.geomspace(abs(lo), abs(hi), args.steps)
    if args.sweep == "speed" and min(lo, hi) < 0:
        raise ValueError(f"--range {lo:g} {hi:g}: speeds must be >= 0 m/s")
    check = _bounds.speed if args.sweep == "speed" else _bounds.heading
    for v in (lo, hi):
        check("--range", v)
    return np.linspace(lo, hi, args.steps)


def evaluate(args):
    """Build the sweep and evaluate the model; returns (sweep values, SteadyStateResult)."""
    from .. import steady_state

    vehicle, soil = _bounds.presets(args)
    if not (0.0 <= args.slope_deg < 90.0) or not math.isfinite(args.slope_deg):
        raise ValueError(f"--slope-deg = {args.slope_deg:g} is out of range; accepted range [0, 90) deg")
    _bounds.speed("--speed", args.speed)
    _bounds.radius("--radius", args.radius)
    _bounds.heading("--heading-deg", args.heading_deg)
    check_number("--accel", args.accel, -_bounds.MAX_ACCEL, _bounds.MAX_ACCEL, unit="m/s^2")
    values = _sweep_values(args)
    heading = np.radians(args.heading_deg)
    speed, curvature = args.speed, 1.0 / args.radius
    if args.sweep == "heading":
        heading = np.radians(values)
    elif args.sweep == "radius":
        curvature = 1.0 / values
    else:
        speed = values
    res = steady_state(vehicle, soil, slope=np.radians(args.slope_deg), heading=heading,
                       speed=speed, curvature=curvature, accel=args.accel)
    return values, res


def run(args) -> int:
    values, res = evaluate(args)
    unit = {"heading": "deg", "radius": "m", "speed": "m/s"}[args.sweep]
    head = (f"{args.sweep + ' ' + unit:>12} {'F_L kN':>8} {'F_R kN':>8} {'W_L kN':>8} {'W_R kN':>8} "
            f"{'Fmax_L':>8} {'Fmax_R':>8} {'slip_L':>7} {'slip_R':>7} {'P_L kW':>8} {'P_R kW':>8}  "
            "limit")
    print(f"trackopt forces: {args.vehicle} on {args.soil}, slope {args.slope_deg:g} deg, "
          + (f"speed {args.speed:g} m/s, " if args.sweep != "speed" else "")
          + (f"radius {args.radius:g} m" if args.sweep != "radius" else "")
          + (f", heading {args.heading_deg:g} deg" if args.sweep != "heading" else ""))
    print(head)
    feas, bind = res.feasible, res.binding_limit
    for k, x in enumerate(values):
        lim = "ok" if feas[k] else f"VIOLATED {bind[k]}"
        print(f"{x:12.4g} {res.F_left[k] / 1e3:8.2f} {res.F_right[k] / 1e3:8.2f} "
              f"{res.W_left[k] / 1e3:8.2f} {res.W_right[k] / 1e3:8.2f} {res.Fmax_left[k] / 1e3:8.2f} "
              f"{res.Fmax_right[k] / 1e3:8.2f} {_slip(res.slip_left[k], feas[k]):>7} "
              f"{_slip(res.slip_right[k], feas[k]):>7} {_kw(res.power_left[k], feas[k]):>8} "
              f"{_kw(res.power_right[k], feas[k]):>8}  {lim}")
    n_bad = int(np.count_nonzero(~feas))
    print(f"{len(values) - n_bad}/{len(values)} points within every traversability limit")
    if args.json:
        data = dict(vehicle=args.vehicle, soil=args.soil, slope_deg=args.slope_deg, sweep=args.sweep,
                    values=values.tolist(), feasible=feas.tolist(), binding_limit=bind.tolist(),
                    result=res.to_dict())
        write_json(args.json, data, indent=1)
    if args.plot:
        from ..plots.forces import plot_forces
        plot_forces(values, res, sweep=args.sweep, path=args.plot,
                    title=f"{args.vehicle} on {args.soil}, slope {args.slope_deg:g} deg")
        print(f"plot written to {args.plot}")
    return 0


def _slip(v, ok):
    return f"{v:7.3f}" if ok else "   >lim"


def _kw(v, ok):
    return f"{v / 1e3:8.2f}" if ok else "     n/a"
