"""Drawing a study (``trackopt report``): energy against a numeric varied key per category, the
feasibility map of the grid, and the minimum-time / minimum-energy trade-off."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from ..plots._fig import new_figure, save

_STATUS_COLORS = {"optimal": "C2", "infeasible": "C3", "failed": "C1", "error": "k"}


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _keys(rows, varied):
    numeric = [k for k in varied if all(_is_num(r.get(k)) for r in rows)]
    categorical = [k for k in varied if k not in numeric]
    return numeric, categorical


def summarise(rows: list[dict], varied: list[str]) -> str:
    """A short text summary: counts per status and the energy range of the optimal cases."""
    counts = defaultdict(int)
    for r in rows:
        counts[r["status"]] += 1
    opt = [r["energy"] for r in rows if r["status"] == "optimal" and r.get("energy") is not None]
    text = f"{len(rows)} cases: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    if opt:
        text += f"; energy of optimal cases {min(opt) / 1e3:.1f} to {max(opt) / 1e3:.1f} kJ"
    return text


def plot_study(rows: list[dict], varied: list[str], path=None, title: str = ""):
    """Three panels: energy vs the first numeric key (one line per value of the first categorical
    key); the feasibility map over the first two varied keys; duration vs energy per objective."""
    if not rows:
        raise ValueError("the study has no results to draw")
    numeric, categorical = _keys(rows, varied)
    fig, axes = new_figure(1, 3, figsize=(15, 4.5))
    ax_e, ax_f, ax_t = axes[0]

    # 1. energy vs the first numeric key
    xk = numeric[0] if numeric else None
    gk = next((k for k in categorical if k != "objective.type"), None)
    if xk is not None:
        groups = defaultdict(list)
        for r in rows:
            if r["status"] == "optimal" and r.get("energy") is not None and \
                    r.get("objective.type", "energy") in ("energy", None):
                groups[r.get(gk) if gk else ""].append((r[xk], r["energy"]))
        for g, pts in sorted(groups.items(), key=lambda kv: str(kv[0])):
            pts.sort()
            xs, es = zip(*pts)
            ax_e.plot(xs, np.asarray(es) / 1e3, "o-", label=str(g) if g else None)
        bad = [(r[xk], r["status"]) for r in rows if r["status"] != "optimal"]
        for x, st in bad:
            ax_e.axvline(x, color=_STATUS_COLORS.get(st, "k"), alpha=0.15)
        ax_e.set_xlabel(xk)
        if any(groups) and gk:
            ax_e.legend(title=gk, fontsize=8)
    ax_e.set_ylabel("energy (kJ)")
    ax_e.set_title("energy of optimal cases")
    ax_e.grid(True, alpha=0.3)

    # 2. feasibility map over the first two varied keys
    k1 = varied[0]
    k2 = varied[1] if len(varied) > 1 else None
    v1 = sorted({str(r.get(k1)) for r in rows}, key=_sort_key)
    v2 = sorted({str(r.get(k2)) for r in rows}, key=_sort_key) if k2 else [""]
    for r in rows:
        i = v1.index(str(r.get(k1)))
        j = v2.index(str(r.get(k2))) if k2 else 0
        ax_f.scatter(i, j, s=160, marker="s", color=_STATUS_COLORS.get(r["status"], "k"))
    ax_f.set_xticks(range(len(v1)), v1, rotation=30, fontsize=8)
    ax_f.set_yticks(range(len(v2)), v2, fontsize=8)
    ax_f.set_xlabel(k1)
    ax_f.set_ylabel(k2 or "")
    for st, col in _STATUS_COLORS.items():
        ax_f.scatter([], [], marker="s", color=col, label=st)
    ax_f.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax_f.set_title("feasibility of the grid")

    # 3. trade-off: duration vs energy, per objective type
    for obj, marker in (("energy", "o"), ("time", "^"), ("weighted", "s")):
        pts = [(r["duration"], r["energy"]) for r in rows if r["status"] == "optimal"
               and r.get("objective.type", "energy") == obj and r.get("energy") is not None
               and r.get("duration") is not None]
        if pts:
            d, e = zip(*pts)
            ax_t.scatter(d, np.asarray(e) / 1e3, marker=marker, label=f"min {obj}")
    ax_t.set_xlabel("duration (s)")
    ax_t.set_ylabel("energy (kJ)")
    ax_t.set_title("minimum time vs minimum energy")
    ax_t.grid(True, alpha=0.3)
    if ax_t.collections:
        ax_t.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    if path:
        save(fig, path)
    return fig


def _sort_key(s: str):
    try:
        return (0, float(s), "")
    except ValueError:
        return (1, 0.0, s)
