"""A driven path on one page: the path over the terrain coloured by speed (an infeasible stretch
marked), the speed against the speed-limit curve along s, and both tracks' forces against
+-Fmax along s."""

from __future__ import annotations

import numpy as np

from ._fig import new_figure, save


def plot_drive(result, path=None):
    """Draw a ``DriveResult``; saves to ``path`` when given; returns the figure."""
    tr = result.trajectory
    geom = getattr(result, "geometry", None)
    prob = result.problem
    fig, axes = new_figure(3, 1, figsize=(9, 12))
    ax = axes[0, 0]
    gx_all = geom.x if geom is not None else tr["x"]
    gy_all = geom.y if geom is not None else tr["y"]
    if prob is not None and len(gx_all):
        pad = 0.08 * max(np.ptp(gx_all), np.ptp(gy_all), 1.0)
        gx = np.linspace(gx_all.min() - pad, gx_all.max() + pad, 80)
        gy = np.linspace(gy_all.min() - pad, gy_all.max() + pad, 80)
        b = getattr(prob.terrain, "bounds", None)
        if b is not None:
            gx, gy = np.clip(gx, b[0], b[1]), np.clip(gy, b[2], b[3])
        X, Y = np.meshgrid(gx, gy)
        Z = np.asarray(prob.terrain.elevation(X, Y), dtype=float) + 0 * X
        if np.ptp(Z) > 1e-9:
            cs = ax.contour(X, Y, Z, levels=12, colors="0.6", linewidths=0.7)
            ax.clabel(cs, fontsize=7, fmt="%.0f m")
    ax.plot(gx_all, gy_all, "-", color="0.75", lw=3, zorder=1, label="path")
    if len(tr["x"]):
        sc = ax.scatter(tr["x"], tr["y"], c=tr["speed"], s=6, cmap="plasma", zorder=3)
        fig.colorbar(sc, ax=ax, label="speed (m/s)")
    inf = result.stats.get("infeasible")
    if inf and geom is not None:
        m = (geom.s >= inf["s_from"] - 1e-9) & (geom.s <= inf["s_to"] + 1e-9)
        ax.plot(geom.x[m], geom.y[m], "r-", lw=5, alpha=0.7, zorder=4,
                label=f"cannot be driven: {inf.get('limit')}")
        ax.plot([inf["x_from"]], [inf["y_from"]], "rx", ms=10, zorder=5)
    ax.plot([gx_all[0]], [gy_all[0]], "go", ms=8, label="start", zorder=5)
    ax.plot([gx_all[-1]], [gy_all[-1]], "r*", ms=12, label="end", zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{getattr(prob, 'name', '')}: {result.status}")
    ax.legend(fontsize=8, loc="best")

    ax = axes[1, 0]
    s_all = geom.s if geom is not None else tr["s"]
    lim = tr.get("speed_limit")
    if lim is not None:
        ax.plot(tr["s"], lim, "C3--", lw=1, label="speed limit (highest admissible speed)")
    ax.plot(tr["s"], tr["speed"], "k-", label="speed")
    ax.set_xlim(0, float(s_all[-1]) if len(s_all) else 1.0)
    ax.set_xlabel("s along the path (m)")
    ax.set_ylabel("speed (m/s)")
    if inf:
        ax.axvspan(inf["s_from"], max(inf["s_to"], inf["s_from"] + 1e-3 * s_all[-1]), color="r",
                   alpha=0.2)
    ax.legend(fontsize=8)

    ax = axes[2, 0]
    for side, col in (("left", "C0"), ("right", "C3")):
        ax.plot(tr["s"], tr[f"F_{side}"] / 1e3, col + "-", label=f"F_{side}")
        ax.plot(tr["s"], tr[f"Fmax_{side}"] / 1e3, col + "--", lw=0.8, label=f"+-Fmax_{side}")
        ax.plot(tr["s"], -tr[f"Fmax_{side}"] / 1e3, col + "--", lw=0.8)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlim(0, float(s_all[-1]) if len(s_all) else 1.0)
    ax.set_xlabel("s along the path (m)")
    ax.set_ylabel("track force (kN)")
    ax.legend(fontsize=8, ncol=2)
    for a in axes.ravel():
        a.grid(True, alpha=0.3)
    if path:
        save(fig, path)
    return fig
