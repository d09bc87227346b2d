"""Terrain figures: a hillshade of the elevation with the traversability map over it."""

from __future__ import annotations

import numpy as np

from ._fig import new_figure, save


def hillshade(z, dx, dy, azimuth_deg=315.0, altitude_deg=45.0):
    """Lambertian hillshade in [0, 1] of an elevation array indexed [row north, column east]."""
    gy, gx = np.gradient(np.asarray(z, float), dy, dx)
    slope = np.arctan(np.hypot(gx, gy))
    aspect = np.arctan2(-gy, -gx)                    # direction of steepest descent
    az, alt = np.radians(90.0 - azimuth_deg), np.radians(altitude_deg)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return np.clip(shade, 0.0, 1.0)


def plot_traversability(tmap, path=None, *, title="", paths=(), start=None, goal=None,
                        obstacles=()):
    """Hillshade of ``tmap.terrain`` on the map's cells, coloured by the fraction of directions
    that can be held straight (0 red .. 1 green), hatched where no direction can be held, with the
    critical climbing heading as contour lines; ``paths`` = [(x, y, label), ...] drawn on top.
    Returns the figure (saved to ``path`` when given)."""
    X, Y = np.meshgrid(tmap.x, tmap.y)
    z = np.asarray(tmap.terrain.elevation(X, Y), float)
    dx = float(tmap.x[1] - tmap.x[0])
    dy = float(tmap.y[1] - tmap.y[0])
    fig, axes = new_figure(1, 2, figsize=(13, 5.5))
    ext = (tmap.x[0], tmap.x[-1], tmap.y[0], tmap.y[-1])
    shade = hillshade(z, dx, dy)
    frac = tmap.fraction_straight
    for ax, field, label, cmap in ((axes[0, 0], frac, "fraction of directions holdable straight",
                                    "RdYlGn"),
                                   (axes[0, 1], tmap.fraction_turn,
                                    "fraction of directions with both min-radius turns", "RdYlGn")):
        ax.imshow(shade, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1)
        im = ax.imshow(field, origin="lower", extent=ext, cmap=cmap, vmin=0, vmax=1, alpha=0.55)
        fig.colorbar(im, ax=ax, shrink=0.8, label=label)
        none = np.where(field <= 0.0, 1.0, np.nan)
        ax.contourf(X, Y, none, levels=[0.5, 1.5], colors="none", hatches=["xx"])
        for px, py, lab in paths:
            ax.plot(px, py, lw=1.8, label=lab)
        if start is not None:
            ax.plot(start[0], start[1], "o", color="k", label="start")
        if goal is not None:
            ax.plot(goal[0], goal[1], "*", color="k", ms=12, label="goal")
        for ox, oy, r in obstacles:
            ax.add_patch(_circle(ox, oy, r))
        ax.set_xlabel("x east, m")
        ax.set_ylabel("y north, m")
        ax.set_aspect("equal")
        if paths or start is not None:
            ax.legend(loc="upper right", fontsize=8)
    psi = np.degrees(tmap.critical_heading)
    if np.any(np.isfinite(psi) & (psi > 0)):
        cs = axes[0, 0].contour(X, Y, np.nan_to_num(psi, nan=180.0), levels=[15, 30, 45, 60],
                                colors="k", linewidths=0.6)
        axes[0, 0].clabel(cs, fmt="psi_c %g", fontsize=7)
    axes[0, 0].set_title(title or "traversability (straight, nominal speed)")
    axes[0, 1].set_title(f"turns at R = {tmap.table.min_radius:g} m")
    if path is not None:
        save(fig, path)
    return fig


def _circle(x, y, r):
    from matplotlib.patches import Circle

    return Circle((x, y), r, fill=False, color="k", lw=1.2)
