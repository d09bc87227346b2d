"""A solved transient traverse on one page: the path with the body axis and the side-slip
angle shown, both tracks' slips against the slip bound, the thrusts against +-Fmax, and the
sprocket speeds (with the quasi-steady warm start's when it is at hand)."""

from __future__ import annotations

import os

import numpy as np

from .._format import format_finite
from ._fig import finish, heading_axis, new_figure, terrain_contours, twin_axis


def plot_transient_result(result, path: str | os.PathLike | None = None):
    """Draw a ``trackopt.Result`` of ``TransientCollocation``; saves to ``path`` when given;
    returns the figure."""
    tr = result.trajectory
    for key in ("side_slip", "omega_sL", "slip_left", "thrust_left"):
        if key not in tr:
            raise ValueError(f"plot_transient_result needs a transient result (trajectory has no "
                             f"{key!r}); use Result.plot for quasi-steady results")
    prob = result.problem
    fig, axes = new_figure(2, 2, figsize=(12, 9))
    t, x, y = tr["t"], tr["x"], tr["y"]

    ax = axes[0, 0]
    terrain_contours(ax, prob, x, y, pad=0.15, n=50, levels=10, color="0.7")
    beta = np.degrees(tr["side_slip"])
    lim = max(float(np.max(np.abs(beta))), 1e-3)
    sc = ax.scatter(x, y, c=beta, s=10, cmap="coolwarm", vmin=-lim, vmax=lim, zorder=3)
    fig.colorbar(sc, ax=ax, label="side-slip angle atan2(v, u) (deg)")
    step = max(1, len(x) // 20)
    yaw = tr["yaw"][::step]
    ax.quiver(x[::step], y[::step], np.cos(yaw), np.sin(yaw), angles="xy", scale=22, width=0.004,
              color="k", zorder=4, label="body axis")
    # the velocity direction differs from the body axis by the side slip (on a plane: exact)
    vdir = yaw + tr["side_slip"][::step]
    ax.quiver(x[::step], y[::step], np.cos(vdir), np.sin(vdir), angles="xy", scale=22,
              width=0.003, color="C1", zorder=4, label="velocity")
    qs = result.stats.get("quasi_steady")
    if qs is not None and getattr(qs, "status", "") == "optimal":
        ax.plot(qs.trajectory["x"], qs.trajectory["y"], "--", color="0.4", lw=1,
                label="quasi-steady warm start")
    if prob is not None:
        ax.plot([prob.start.x], [prob.start.y], "go", ms=8, label="start")
        ax.plot([prob.goal.x], [prob.goal.y], "r*", ms=12, label="goal")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{getattr(prob, 'name', '')}: {result.status}, "
                 f"T = {format_finite(result.duration, '.3g')} s, "
                 f"E = {format_finite(result.energy / 1e3, '.4g')} kJ", fontsize=10)
    ax.legend(fontsize=7, loc="best")

    ax = axes[0, 1]
    smax = prob.model.max_slip if prob is not None else None
    ax.plot(t, tr["slip_left"], "C0-", label="slip left")
    ax.plot(t, tr["slip_right"], "C3-", label="slip right")
    if smax is not None:
        ax.axhline(smax, color="k", ls="--", lw=0.8, label=f"+-max_slip = {smax:g}")
        ax.axhline(-smax, color="k", ls="--", lw=0.8)
        lo = min(float(np.min(tr["slip_left"])), float(np.min(tr["slip_right"])))
        hi = max(float(np.max(tr["slip_left"])), float(np.max(tr["slip_right"])))
        pad = 0.2 * max(hi - lo, 1e-3)
        ax.set_ylim(max(lo - pad, -1.05 * smax), min(hi + pad, 1.05 * smax))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("track slip 1 - u_t / (r omega_s) (-)")
    heading_axis(ax, t, tr["heading"], style="C2:", lw=0.9, fontsize=7, loc="lower right")

    ax = axes[1, 0]
    margin = prob.limits.traction_margin if prob is not None else 1.0
    for side, col in (("left", "C0"), ("right", "C3")):
        ax.plot(t, tr[f"thrust_{side}"] / 1e3, col + "-", label=f"thrust {side}")
        ax.plot(t, tr[f"Fy_{side}"] / 1e3, col + ":", lw=0.9, label=f"lateral {side}")
        fm = tr[f"Fmax_{side}"] / 1e3
        ax.plot(t, fm, col + "--", lw=0.8, label=f"+-Fmax {side}")
        ax.plot(t, -fm, col + "--", lw=0.8)
        if margin < 1.0:
            ax.plot(t, margin * fm, col + "-.", lw=0.6)
            ax.plot(t, -margin * fm, col + "-.", lw=0.6)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("track force (kN)")
    ax.legend(fontsize=7, ncol=2)

    ax = axes[1, 1]
    ax.plot(t, tr["omega_sL"], "C0-", label="omega_sL")
    ax.plot(t, tr["omega_sR"], "C3-", label="omega_sR")
    if qs is not None and getattr(qs, "status", "") == "optimal":
        q = qs.trajectory
        ax.plot(q["t"], q["sprocket_speed_left"], "C0--", lw=0.8, label="quasi-steady L")
        ax.plot(q["t"], q["sprocket_speed_right"], "C3--", lw=0.8, label="quasi-steady R")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("sprocket speed (rad/s)")
    twin_axis(ax, t, tr["speed"], label="CG speed (m/s)", ylabel="speed (m/s)", fontsize=7)
    return finish(fig, axes, path)
