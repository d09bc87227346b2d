"""The one validator of numbers and ranges: every dataclass, loader and factory of trackopt checks
its numbers here, so every bad value is reported the same way, as one ``ValueError`` naming the
field, the value and the accepted range (``limits.traction_margin = 1.5 is out of range;
accepted range (0, 1]``). Imports nothing of trackopt (the bottom layer).
"""

from __future__ import annotations

import math
import numbers


def _is_real(value) -> bool:
    """A real number: Python's int and float and numpy's scalars alike (``np.float32``,
    ``np.int64`` register as ``numbers.Real``); bools (Python's and numpy's) are not numbers."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and \
        type(value).__name__ != "bool_"


def check_keys(where: str, given, accepted, *, table: bool = True, qualifier: str = "") -> None:
    """Refuse keys of ``given`` (a mapping or its keys) that are not in ``accepted``: one
    ``ValueError`` naming the first unknown one as ``where.key`` (and any others), with the
    accepted keys (in their order, or sorted when ``accepted`` is a set), e.g.
    ``limits.max_sped: unknown key (accepted in [limits]: traction_margin, ...)``. ``table``:
    ``where`` is a table of a file (said as ``in [where]``); ``qualifier`` narrows it
    (``for type = "plane"``)."""
    unknown = sorted(set(given) - set(accepted))
    if not unknown:
        return
    names = sorted(accepted) if isinstance(accepted, (set, frozenset)) else list(accepted)
    also = f" (and {', '.join(unknown[1:])})" if len(unknown) > 1 else ""
    ctx = (f" in [{where}]" if table else "") + (f" {qualifier}" if qualifier else "")
    raise ValueError(f"{where}.{unknown[0]}: unknown key{also} (accepted{ctx}: {', '.join(names)})")


def range_text(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
               hi_open: bool = False) -> str:
    """The interval as text: ``[0, 1)``, ``(0, inf)``, ``(-inf, 5]``."""
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    return f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{right}"


def check_number(name: str, value, lo: float | None = None, hi: float | None = None, *,
                 lo_open: bool = False, hi_open: bool = False, optional: bool = False,
                 unit: str = "") -> float | None:
    """``value`` as a float when it is a finite number in the range (None when ``optional`` and
    None); else ``ValueError`` naming ``name``, the value, the range and ``unit``."""
    rng = range_text(lo, hi, lo_open=lo_open, hi_open=hi_open) + (f" {unit}" if unit else "")
    if value is None:
        if optional:
            return None
        raise ValueError(f"{name} is required (a number in {rng})")
    if not _is_real(value):
        raise ValueError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} = {v!r} is not finite; accepted range {rng}")
    if (lo is not None and (v < lo or (lo_open and v == lo))) or \
            (hi is not None and (v > hi or (hi_open and v == hi))):
        raise ValueError(f"{name} = {v:g} is out of range; accepted range {rng}")
    return v


def check_int(name: str, value, lo: int | None = None, hi: int | None = None, *,
              optional: bool = False) -> int | None:
    """``value`` when it is an integer (not a bool) in [lo, hi]; else ``ValueError``."""
    if value is None and optional:
        return None
    if not _is_real(value) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer in {range_text(lo, hi)}, got {value!r}")
    value = int(value)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ValueError(f"{name} = {value!r} is out of range; accepted range {range_text(lo, hi)}")
    return value


def check_bool(name: str, value) -> bool:
    """``value`` when it is True or False; else ``ValueError``."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return value


def check_choice(name: str, value, choices) -> str:
    """``value`` when it is one of ``choices``; else ``ValueError`` listing them."""
    if value not in choices:
        raise ValueError(f"{name} = {value!r} is not known (accepted: "
                         f"{', '.join(repr(c) for c in choices)})")
    return value
