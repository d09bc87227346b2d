"""Steady turn of the transient model: turning radius along the continuation path against the
steering input, beside the no-slip kinematic radius, and the turn's circle with the track forces."""

from __future__ import annotations

import math

import numpy as np

from ._fig import new_figure, save


def plot_turn(turn, vehicle, *, path=None, title=""):
    """Left: |R| against the steering ratio e = omega_sR/omega_sL along the continuation from
    straight running (model) and the kinematic (B/2)(e+1)/(e-1). Right: the CG circle, seen from
    above, with the vehicle outline and the left/right net track forces as arrows.
    Returns the figure (saved when ``path`` is given)."""
    from ..models.steady_turn import difference_to_steering_ratio, kinematic_radius

    fig, ax = new_figure(1, 2, figsize=(11, 4.6))
    a, b = ax[0, 0], ax[0, 1]
    d = np.asarray(turn.path["delta"][1:], float)
    R = np.abs(np.asarray(turn.path["radius"][1:], float))
    if d.size:
        e = difference_to_steering_ratio(np.abs(d))
        a.plot(e, R, "C0o-", ms=3, label="transient model (continuation path)")
        ek = np.linspace(max(1.0 + 1e-3, e.min()), max(e.max(), 1.0 + 2e-3), 200)
        a.plot(ek, kinematic_radius(vehicle.tread, ek), "k--", lw=1, label="no-slip kinematic")
        a.set_yscale("log")
    a.set_xlabel("steering ratio e = outer / inner sprocket speed")
    a.set_ylabel("turning radius |R| (m)")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    a.set_title(f"{turn.status}: R = {turn.radius:.4g} m" if math.isfinite(turn.radius)
                else f"{turn.status}: straight")
    # the circle and the vehicle (CG at the origin, x forward)
    if math.isfinite(turn.radius) and abs(turn.radius) < 1e5:
        Rr = turn.radius
        th = np.linspace(0, 2 * np.pi, 200)
        b.plot(Rr * np.sin(th), Rr * (1 - np.cos(th)), "0.6", lw=1, label="CG path")
    L, B = vehicle.contact_length, vehicle.tread
    xc = -vehicle.cg_offset
    for side, y in (("left", 0.5 * B), ("right", -0.5 * B)):
        b.add_patch(_rect(xc - L / 2, y - vehicle.track_width / 2, L, vehicle.track_width))
        F = turn.outputs[f"Fx_{side}"]
        Fy = turn.outputs[f"Fy_{side}"]
        scale = 0.5 * L / max(vehicle.weight * 0.5, 1.0)
        b.arrow(xc, y, F * scale, Fy * scale, width=0.03 * B, color="C3" if side == "right" else "C0",
                length_includes_head=True)
        b.annotate(f"{side}: Fx {F / 1e3:.1f} kN, Fy {Fy / 1e3:.1f} kN, slip {turn.outputs[f'slip_{side}']:.3f}",
                   (xc - L / 2, y + (0.6 if y > 0 else -0.9) * vehicle.track_width), fontsize=7)
    beta = turn.side_slip
    b.arrow(0, 0, math.cos(beta) * 0.4 * L, math.sin(beta) * 0.4 * L, width=0.01 * B, color="k")
    span = max(1.2 * L, 2.5 * B)
    lim = min(abs(turn.radius) * 2.2, 50 * span) if math.isfinite(turn.radius) else span
    lim = max(lim, span)
    b.set_xlim(-lim / 2, lim / 2)
    b.set_ylim(-span, lim if turn.radius > 0 else span)
    if turn.radius < 0:
        b.set_ylim(-lim, span)
    b.set_aspect("equal", adjustable="box")
    b.set_xlabel("x forward (m)")
    b.set_ylabel("y left (m)")
    b.set_title(f"side-slip {math.degrees(beta):.2f} deg, a_y {turn.lateral_acceleration / 9.81:.3f} g")
    b.grid(True, alpha=0.3)
    fig.suptitle(title)
    if path:
        save(fig, path)
    return fig


def _rect(x, y, w, h):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, fc="0.85", ec="k", lw=0.8)
