"""``trackopt presets``: list the vehicle and soil presets with their values and sources."""

from __future__ import annotations

import math

from ._output import write_json


def register(sub):
    p = sub.add_parser("presets", help="list vehicle and soil presets with values and sources")
    p.add_argument("kind", nargs="?", choices=["vehicles", "soils", "all"], default="all")
    p.add_argument("--json", metavar="FILE", help="write the presets as JSON ('-' for stdout)")
    p.set_defaults(run=run)


def _fmt(name, value):
    if value is None:
        return "None"
    if name == "friction_angle":
        return f"{math.degrees(value):.4g} deg"
    return f"{value:.6g}"


def _rows(registry, cls):
    units = {d["name"]: d["unit"] for d in cls.describe()}
    for name, obj in registry.items():
        vals = {k: getattr(obj, k) for k in units}
        yield name, obj, vals, units


def run(args) -> int:
    from .. import soils, vehicles
    from ..params import Soil, Vehicle

    groups = []
    if args.kind in ("vehicles", "all"):
        groups.append(("vehicles", vehicles, Vehicle))
    if args.kind in ("soils", "all"):
        groups.append(("soils", soils, Soil))
    if args.json:
        data = {g: {n: dict(values=v, units=u, source=o.source) for n, o, v, u in _rows(reg, cls)}
                for g, reg, cls in groups}
        write_json(args.json, data, indent=2)
        return 0
    for g, reg, cls in groups:
        print(f"== {g} ==")
        for name, obj, vals, units in _rows(reg, cls):
            print(f"{name}")
            shown = "  ".join(f"{k}={_fmt(k, v)}" + ("" if units[k] in ("-",) or v is None or
                                                     k == "friction_angle" else f" {units[k]}")
                              for k, v in vals.items() if v is not None)
            print(f"  {shown}")
            print(f"  source: {obj.source}")
        print()
    return 0
