"""Number formatting shared by the summaries and the plots (imports nothing of trackopt)."""

from __future__ import annotations

import math


def format_finite(v, spec: str) -> str:
    """``v`` formatted, or "-" when it is not a finite number."""
    try:
        return format(v, spec) if math.isfinite(v) else "-"
    except (TypeError, ValueError):
        return "-"
