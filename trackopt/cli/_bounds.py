"""Accepted ranges (and preset names) of the manoeuvre flags of ``trackopt forces`` and ``trackopt turn``.

The problem files bound every number where it enters (``docs/conventions.md``, accepted ranges);
these flags had only finiteness checks, and absurd but finite values printed NaN tables or
300-digit numbers with exit code 0 (``trackopt forces --heading-deg inf --sweep speed`` printed
``nan`` in every row; ``--accel 1e300`` a 300-digit force; ``trackopt turn --speed 1e300`` a
"failed" turn with NaN forces). Each bound is one line naming the flag, the value and the range.
"""

from __future__ import annotations

import math

from .._validate import check_number

#: Speed flags, m/s. 100 m/s (360 km/h) is five times the fastest tracked vehicles (about 20 m/s)
#: and of the 40-70 km/h of Tang et al. (2017); the quasi-steady model gave NaN from 1e100 m/s and
#: the transient steady turn found no straight-running equilibrium at 1e300 m/s.
MAX_SPEED = 100.0

#: Heading flags, deg: two turns either way, as ``start.yaw_deg`` in problem files (1e300 deg is
#: finite, but its radians have lost every digit of the angle).
MAX_HEADING_DEG = 720.0

#: ``forces --accel``, m/s^2: 10 g, ten times what a track's traction can give (about mu g); the
#: model's forces overflowed the table at 1e300 m/s^2.
MAX_ACCEL = 100.0

#: Smallest ``forces`` turning radius, m. 1 cm is a pivot turn on the spot for every preset (the
#: smallest tread, the scale ATV's, is 0.2 m); at 1e-300 m the curvature overflowed the forces.
MIN_RADIUS = 0.01


def speed(flag: str, value: float, *, positive: bool = False) -> float:
    """``value`` of a speed flag when in [0, MAX_SPEED] (``positive``: (0, MAX_SPEED]) m/s."""
    return check_number(flag, value, 0.0, MAX_SPEED, lo_open=positive, unit="m/s")


def heading(flag: str, value: float) -> float:
    """``value`` of a heading flag when in [-MAX_HEADING_DEG, MAX_HEADING_DEG] deg."""
    return check_number(flag, value, -MAX_HEADING_DEG, MAX_HEADING_DEG, unit="deg")


def radius(flag: str, value: float) -> float:
    """``value`` of a radius flag: inf (straight) or MIN_RADIUS <= |R| < inf m, either sign."""
    if math.isinf(value):
        return value
    if not (math.isfinite(value) and abs(value) >= MIN_RADIUS):
        raise ValueError(f"{flag} = {value:g} is out of range; accepted: |R| >= {MIN_RADIUS:g} m "
                         "(negative = right turn; inf for straight driving)")
    return value


def presets(args):
    """(Vehicle, Soil) of ``--vehicle`` and ``--soil``; an unknown name is one line that names
    the flag (the presets' KeyError named neither flag nor field)."""
    from .. import soils, vehicles

    out = []
    for flag, table, name in (("--vehicle", vehicles, args.vehicle), ("--soil", soils, args.soil)):
        try:
            out.append(table[name])
        except KeyError as exc:
            raise ValueError(f"{flag}: {exc.args[0] if exc.args else name}") from None
    return tuple(out)
