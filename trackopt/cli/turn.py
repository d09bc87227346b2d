"""``trackopt turn``: a steady turn of the transient 3-DOF model (Tang et al. 2017, §3): turning radius,
side-slip, track slips, forces, loads and sprocket powers for a steering input."""

from __future__ import annotations

import math

from . import _bounds
from ._output import write_json


def register(sub):
    p = sub.add_parser(
        "turn", help="steady turn of the transient model for a steering input",
        description="Solve the transient 3-DOF model (shear stress integrated over each contact "
                    "patch, docs/physics.md) in a steady turn, by continuation from straight running, "
                    "and print radius, side-slip, slips, forces, loads and sprocket powers.")
    p.add_argument("--vehicle", default="tang2017", help="vehicle preset (trackopt presets vehicles)")
    p.add_argument("--soil", default="tang_sand", help="soil preset (trackopt presets soils)")
    p.add_argument("--speed", type=float, default=10.0,
                   help="CG ground speed, m/s (0, 100]; with --speed-reference sprocket: mean rim speed")
    p.add_argument("--speed-reference", choices=["cg", "sprocket"], default="cg")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--steering-ratio", type=float,
                   help="omega_sR / omega_sL (> 1 turns left, < 1 right)")
    g.add_argument("--speed-difference-ratio", type=float,
                   help="Delta u / u = (r omega_sR - r omega_sL) / u_r in (-2, 2) (default 0.05)")
    p.add_argument("--slope-deg", type=float, default=0.0, help="slope inclination, deg [0, 90)")
    p.add_argument("--heading-deg", type=float, default=0.0, help="heading from the uphill fall line, deg [-720, 720]")
    p.add_argument("--pressure", default="trapezoid",
                   help="normal pressure: uniform | trapezoid (k2 from load transfer) | "
                        "trapezoid:K2 | dual:K (K in 1/m^2, |K| <= 4/L^2)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="FILE", help="draw radius vs steering ratio and the turn")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..models.steady_turn import steady_turn, understeer_from_turn

    vehicle, soil = _bounds.presets(args)
    if not math.isfinite(args.slope_deg) or not 0.0 <= args.slope_deg < 90.0:
        raise ValueError(f"--slope-deg = {args.slope_deg:g} is out of range; accepted range [0, 90) deg")
    _bounds.heading("--heading-deg", args.heading_deg)
    _bounds.speed("--speed", args.speed, positive=True)
    kw = dict(speed=args.speed, slope=math.radians(args.slope_deg),
              heading=math.radians(args.heading_deg), pressure=args.pressure,
              speed_reference=args.speed_reference)
    if args.steering_ratio is not None:
        kw["steering_ratio"] = args.steering_ratio
    else:
        kw["speed_difference_ratio"] = (0.05 if args.speed_difference_ratio is None
                                        else args.speed_difference_ratio)
    r = steady_turn(vehicle, soil, **kw)
    o = r.outputs
    print(f"trackopt turn: {args.vehicle} on {args.soil}, slope {args.slope_deg:g} deg, heading "
          f"{args.heading_deg:g} deg, pressure {args.pressure}")
    print(f"status: {r.status} ({r.message})")
    print(f"  steering ratio e = {r.steering_ratio:.5g}, Delta u/u = {r.speed_difference_ratio:.5g}")
    print(f"  CG speed {r.speed:.4g} m/s, mean rim speed {r.mean_rim_speed:.4g} m/s")
    rad = f"{r.radius:.5g} m" if math.isfinite(r.radius) else "inf (straight)"
    print(f"  radius {rad}, yaw rate {r.yaw_rate:.5g} rad/s, side-slip "
          f"{math.degrees(r.side_slip):.4g} deg, lateral acceleration {r.lateral_acceleration / 9.81:.4g} g")
    if r.ok and r.curvature != 0 and r.speed_difference_ratio != 0:
        print(f"  under-steer parameter {understeer_from_turn(r, vehicle.tread):.4g} deg/g, "
              f"yaw-velocity gain {r.yaw_velocity_gain:.4g} 1/s")
    print(f"  {'':6} {'slip':>8} {'Fx kN':>8} {'thrust':>8} {'Fy kN':>8} {'Mz kNm':>8} {'W kN':>8} "
          f"{'omega_s':>8} {'P kW':>8}")
    for side in ("left", "right"):
        print(f"  {side:6} {o[f'slip_{side}']:8.4f} {o[f'Fx_{side}'] / 1e3:8.3f} "
              f"{o[f'thrust_{side}'] / 1e3:8.3f} {o[f'Fy_{side}'] / 1e3:8.3f} "
              f"{o[f'Mz_{side}'] / 1e3:8.3f} {o[f'W_{side}'] / 1e3:8.3f} "
              f"{getattr(r, f'sprocket_speed_{side}'):8.3f} {o[f'power_{side}'] / 1e3:8.3f}")
    print(f"  total sprocket power {r.power / 1e3:.4g} kW")
    if args.json:
        write_json(args.json, dict(vehicle=args.vehicle, soil=args.soil, result=r.to_dict()), indent=1)
    if args.plot:
        from ..plots.turn import plot_turn
        plot_turn(r, vehicle, path=args.plot, title=f"{args.vehicle} on {args.soil}")
        print(f"plot written to {args.plot}")
    return 0 if r.ok else 1
