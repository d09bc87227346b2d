"""A solved traverse on one page: the path on the terrain with heading marks, both tracks' forces
against +-Fmax, speed and sprocket power profiles, and the margins to every enforced limit."""

from __future__ import annotations

import os

import numpy as np

from ..problem import seed_label
from ._fig import finish, heading_axis, margin_colours, new_figure, terrain_contours, twin_axis


def plot_result(result, path: str | os.PathLike | None = None):
    """Draw ``result`` (a ``trackopt.Result``); saves to ``path`` when given; returns the figure."""
    tr = result.trajectory
    fig, axes = new_figure(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    x, y, t = tr["x"], tr["y"], tr["t"]
    prob = result.problem
    terrain_contours(ax, prob, x, y)
    worst = np.min(np.stack([v for k, v in tr.items() if k.startswith("limit_")]), axis=0)
    cmap, norm = margin_colours(worst)
    sc = ax.scatter(x, y, c=worst, s=8, cmap=cmap, norm=norm, plotnonfinite=True, zorder=3)
    cb = fig.colorbar(sc, ax=ax, label="worst margin (per weight" +
                      ("; < 0 broken, in reds)" if norm.vmin < 0 else ")"))
    if norm.vmin < 0:
        # ticks on both halves (the default locator spaced for the broken half left the held
        # one, often 1e-3 long, without a number)
        cb.set_ticks(np.r_[np.linspace(norm.vmin, 0.0, 5), np.linspace(0.0, norm.vmax, 3)[1:]])
        cb.ax.axhline(0.0, color="k", lw=1.0)
    step = max(1, len(x) // 25)
    ax.quiver(x[::step], y[::step], np.cos(tr["yaw"][::step]), np.sin(tr["yaw"][::step]),
              angles="xy", scale=25, width=0.004, color="C3", zorder=4)
    seed_path = result.seed_path
    if seed_path:
        ax.plot(seed_path["x"], seed_path["y"], "--", color="C1", lw=1.2, zorder=2,
                label=seed_label(seed_path.get("planner", "")))
    if prob is not None:
        ax.plot([prob.start.x], [prob.start.y], "go", ms=8, label="start")
        ax.plot([prob.goal.x], [prob.goal.y], "r*", ms=12, label="goal")
        for o in prob.limits.obstacles:
            th = np.linspace(0, 2 * np.pi, 100)
            ax.fill(o.x + o.radius * np.cos(th), o.y + o.radius * np.sin(th), color="0.3", alpha=0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    kind = getattr(result, "trajectory_kind", "solution")
    what = str(result.status) if kind == "solution" else f"{result.status}, {kind} (not a solution)"
    if getattr(result, "within_tolerance", False):
        what = f"optimal within tolerance ({result.fine_grid_margin:.2g})"
    ax.set_title(f"{getattr(prob, 'name', '')}: {what}")
    ax.legend(fontsize=8, loc="best")

    ax = axes[0, 1]
    for side, col in (("left", "C0"), ("right", "C3")):
        ax.plot(t, tr[f"F_{side}"] / 1e3, col + "-", label=f"F_{side}")
        ax.plot(t, tr[f"Fmax_{side}"] / 1e3, col + "--", lw=0.8, label=f"+-Fmax_{side}")
        ax.plot(t, -tr[f"Fmax_{side}"] / 1e3, col + "--", lw=0.8)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("track force (kN)")
    ax.legend(fontsize=8)

    ax = axes[1, 0]
    ax.plot(t, tr["speed"], "k-", label="speed (m/s)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("speed (m/s)")
    heading_axis(ax, t, tr["heading"])

    ax = axes[1, 1]
    ax.plot(t, tr["power_left"] / 1e3, "C0-", label="P_left")
    ax.plot(t, tr["power_right"] / 1e3, "C3-", label="P_right")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("sprocket power (kW)")
    twin_axis(ax, t, tr["cumulative_energy"] / 1e6, label="cumulative energy (MJ)", ylabel="energy (MJ)")
    return finish(fig, axes, path)
