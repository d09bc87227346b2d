"""Track forces against heading / radius / speed with the Fmax band (as Milićević & Blagojević (2023), Fig. 9)."""

from __future__ import annotations

import numpy as np

from ._fig import new_figure, save


def plot_forces(values, res, *, sweep="heading", path=None, title="", flat=None):
    """Draw inner/outer track forces (kN) against the sweep with +-Fmax of each track; points where
    a limit is violated are marked. ``flat`` is an optional flat-ground result drawn for reference.
    Returns the figure (and saves it when ``path`` is given)."""
    fig, ax = new_figure(figsize=(8, 5))
    ax = ax[0, 0]
    x = np.asarray(values, dtype=float)
    if sweep == "radius":
        x = np.abs(x)   # right turns have R < 0: plot |R| (inner/outer already follow the sign)
    inner, outer = res.inner_outer("F")
    fmi, fmo = res.inner_outer("Fmax")
    ax.plot(x, outer / 1e3, "C3-", lw=2, label="outer track F")
    ax.plot(x, inner / 1e3, "C0-", lw=2, label="inner track F")
    ax.plot(x, fmo / 1e3, "C3--", lw=1, label="outer +-Fmax")
    ax.plot(x, -fmo / 1e3, "C3--", lw=1)
    ax.plot(x, fmi / 1e3, "C0--", lw=1, label="inner +-Fmax")
    ax.plot(x, -fmi / 1e3, "C0--", lw=1)
    if flat is not None:
        fi, fo = flat.inner_outer("F")
        ax.plot(x, np.broadcast_to(fo, x.shape) / 1e3, "C3:", label="outer, flat ground")
        ax.plot(x, np.broadcast_to(fi, x.shape) / 1e3, "C0:", label="inner, flat ground")
    bad = ~res.feasible
    if np.any(bad):
        ax.plot(x[bad], outer[bad] / 1e3, "kx", ms=5, label="limit violated")
        ax.plot(x[bad], inner[bad] / 1e3, "kx", ms=5)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel({"heading": "heading from uphill psi (deg)", "radius": "turning radius |R| (m)",
                   "speed": "speed V (m/s)"}[sweep])
    if sweep == "radius":
        ax.set_xscale("log")
    ax.set_ylabel("track force (kN)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    if path:
        save(fig, path)
    return fig
