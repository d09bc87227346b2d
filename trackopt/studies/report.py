"""Drawing a study (``trackopt report``): what the objective minimises against a numeric varied
key per category (cases without a solution marked by status), the status of every case over the
grid, and the minimum-time / minimum-energy trade-off when the study varies the objective."""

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


#: What a status means, in the report's legends.
_STATUS_TEXT = {"optimal": "optimal", "infeasible": "infeasible (proven before solving)",
                "failed": "failed (no solution found)", "error": "error (see the table)"}
#: The quantity each objective minimises: (row key, axis label, scale).
_MINIMISED = {"energy": ("energy", "energy (kJ)", 1e-3), "time": ("duration", "duration (s)", 1.0),
              "weighted": ("energy", "energy (kJ)", 1e-3)}


def plot_study(rows: list[dict], varied: list[str], path=None, title: str = "",
               objective: str | None = None):
    """The panels that fit the study: what its objective minimises (energy, or duration for a
    minimum-time study) against the first numeric key, one line per value of the first
    categorical key, with the cases that have no solution marked on the axis by their status;
    the status of every case over the first two varied keys; and, only when the study varies
    the objective, duration against energy per objective. ``objective``: the base problem's
    objective type (None: energy, unless the rows say)."""
    if not rows:
        raise ValueError("the study has no results to draw")
    numeric, categorical = _keys(rows, varied)
    types = sorted({r.get("objective.type") or objective or "energy" for r in rows})
    trade = len(types) > 1
    xk = numeric[0] if numeric else None
    npan = (xk is not None) + 1 + trade
    fig, axes = new_figure(1, npan, figsize=(5.2 * npan + 1, 4.5))
    axes = list(axes[0])
    if xk is not None:
        _value_panel(axes.pop(0), rows, xk, categorical, types)
    _status_panel(axes.pop(0), rows, varied)
    if trade:
        _trade_off_panel(axes.pop(0), rows, objective)
    if title:
        fig.suptitle(title)
    if path:
        save(fig, path)
    return fig


def _value_panel(ax, rows, xk, categorical, types):
    key, label, scale = _MINIMISED.get(types[0], _MINIMISED["energy"])
    gk = next((k for k in categorical if k != "objective.type"), None)
    groups = defaultdict(list)
    for r in rows:
        if r["status"] == "optimal" and r.get(key) is not None and \
                (r.get("objective.type") or types[0]) == types[0]:
            groups[r.get(gk) if gk else ""].append((r[xk], r[key]))
    colour = {}
    for g, pts in sorted(groups.items(), key=lambda kv: str(kv[0])):
        pts.sort()
        xs, vs = zip(*pts)
        (line,) = ax.plot(xs, np.asarray(vs) * scale, "o-", label=str(g) if g else None)
        colour[g] = line.get_color()
    # cases without a solution: a marker on the x axis, in the colour of their group, shaped by
    # their status (explained in the legend)
    marks = {"infeasible": "X", "failed": "v", "error": "s"}
    shown = set()
    for r in rows:
        st = r["status"]
        if st == "optimal" or st not in marks:
            continue
        g = r.get(gk) if gk else ""
        ax.plot([r[xk]], [0.02], marks[st], color=colour.get(g, "0.3"), ms=8, mfc="none",
                transform=ax.get_xaxis_transform(), clip_on=False,
                label=None if st in shown else f"{_STATUS_TEXT[st]}")
        shown.add(st)
    ax.set_xlabel(xk)
    ax.set_ylabel(label)
    ax.set_title(f"{label.split(' (')[0]} of the optimal cases" +
                 (f" (minimum {types[0]})" if types[0] != "energy" else ""))
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(title=gk, fontsize=8)


def _status_panel(ax, rows, varied):
    k1 = varied[0]
    k2 = varied[1] if len(varied) > 1 else None
    v1 = sorted({str(r.get(k1)) for r in rows}, key=_sort_key)
    v2 = sorted({str(r.get(k2)) for r in rows}, key=_sort_key) if k2 else [""]
    for r in rows:
        i = v1.index(str(r.get(k1)))
        j = v2.index(str(r.get(k2))) if k2 else 0
        ax.scatter(i, j, s=160, marker="s", color=_STATUS_COLORS.get(r["status"], "k"))
    ax.set_xticks(range(len(v1)), v1, rotation=30, fontsize=8)
    ax.set_yticks(range(len(v2)), v2, fontsize=8)
    ax.set_xlabel(k1)
    ax.set_ylabel(k2 or "")
    for st in sorted({r["status"] for r in rows}, key=list(_STATUS_COLORS).index):
        ax.scatter([], [], marker="s", color=_STATUS_COLORS[st], label=_STATUS_TEXT[st])
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title("status of every case")


def _trade_off_panel(ax, rows, objective):
    for obj, marker in (("energy", "o"), ("time", "^"), ("weighted", "s")):
        pts = [(r["duration"], r["energy"]) for r in rows if r["status"] == "optimal"
               and (r.get("objective.type") or objective or "energy") == obj
               and r.get("energy") is not None and r.get("duration") is not None]
        if pts:
            d, e = zip(*pts)
            ax.scatter(d, np.asarray(e) / 1e3, marker=marker, label=f"min {obj}")
    ax.set_xlabel("duration (s)")
    ax.set_ylabel("energy (kJ)")
    ax.set_title("minimum time vs minimum energy")
    ax.grid(True, alpha=0.3)
    if ax.collections:
        ax.legend(fontsize=8)


def study_title(out_dir) -> tuple[str, str | None]:
    """(title, objective type) of the study whose results are in ``out_dir``, from its
    ``study.json`` (written by the runner); the folder's name when there is none."""
    import json
    from pathlib import Path

    meta = Path(out_dir) / "study.json"
    try:
        d = json.loads(meta.read_text())
    except (OSError, ValueError):
        return Path(out_dir).name, None
    name, desc = d.get("name") or Path(out_dir).name, d.get("description") or ""
    return (f"{name}: {desc}" if desc else name), d.get("objective")


def _sort_key(s: str):
    try:
        return (0, float(s), "")
    except ValueError:
        return (1, 0.0, s)
