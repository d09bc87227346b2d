"""Figures in the layout of the source papers' figures (used by ``examples/``): families of curves
over heading or radius, one per slope or speed, with the paper's description in the title."""

from __future__ import annotations

import numpy as np

from ._fig import new_figure, save


def plot_family(x, curves, *, xlabel, ylabel, title="", path=None, logx=False, hlines=(),
                vlines=(), shade=None, note=None, figsize=(8, 5), styles=None):
    """One axis with a family of curves.

    ``curves`` maps a legend label to y values (same length as ``x``); ``hlines``/``vlines`` are
    (value, label) pairs drawn dashed; ``shade`` is an optional (x_from, x_to, label) band (e.g.
    the range a paper describes); ``note`` is text placed in the lower corner. Returns the figure
    (saved when ``path`` is given)."""
    fig, ax = new_figure(figsize=figsize)
    ax = ax[0, 0]
    x = np.asarray(x, dtype=float)
    for i, (label, y) in enumerate(curves.items()):
        style = (styles or {}).get(label, {})
        ax.plot(x, np.asarray(y, dtype=float), label=label, **({"lw": 1.8} | style))
    for k, (value, label) in enumerate(hlines):
        ax.axhline(value, color=f"C{7 + k % 3}", ls="--", lw=1, label=label)
    for k, (value, label) in enumerate(vlines):
        ax.axvline(value, color="k", ls=":", lw=1.2, label=label)
    if shade is not None:
        ax.axvspan(shade[0], shade[1], color="0.85", alpha=0.6, label=shade[2], zorder=0)
    ax.axhline(0.0, color="0.5", lw=0.8)
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    if note:
        ax.text(0.01, 0.01, note, transform=ax.transAxes, fontsize=7, va="bottom", ha="left",
                color="0.3", wrap=True)
    if path:
        save(fig, path)
    return fig


def plot_pairs_vs_radius(radii, pairs, *, fmax=None, title="", path=None, note=None):
    """Outer (solid) and inner (dashed) track thrusts (kN) against turning radius, one colour
    per case; ``pairs`` maps a label to (F_outer, F_inner) in N; ``fmax`` an optional (value in N,
    label) drawn as +-Fmax. As Al-Milli et al. (2007), Fig. 7."""
    fig, ax = new_figure(figsize=(8, 5))
    ax = ax[0, 0]
    r = np.asarray(radii, dtype=float)
    for i, (label, (fo, fi)) in enumerate(pairs.items()):
        ax.plot(r, np.asarray(fo) / 1e3, f"C{i}-", lw=1.8, label=f"F_o, {label}")
        ax.plot(r, np.asarray(fi) / 1e3, f"C{i}--", lw=1.8, label=f"F_i, {label}")
    if fmax is not None:
        value, label = fmax
        ax.axhline(value / 1e3, color="k", ls="-.", lw=1.2, label=label)
        ax.axhline(-value / 1e3, color="k", ls="-.", lw=1.2)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("turning radius R (m)")
    ax.set_ylabel("thrust (kN)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best")
    if note:
        ax.text(0.01, 0.01, note, transform=ax.transAxes, fontsize=7, va="bottom", color="0.3")
    if path:
        save(fig, path)
    return fig


def plot_budget(names, ours, paper, *, unit="N", title="", path=None):
    """Grouped bars: our value and the paper's printed value for each term of a budget."""
    fig, ax = new_figure(figsize=(7, 4.5))
    ax = ax[0, 0]
    x = np.arange(len(names))
    w = 0.38
    ax.bar(x - w / 2, ours, w, label="trackopt", color="C0")
    ax.bar(x + w / 2, paper, w, label="paper (printed)", color="C1")
    for xi, (a, b) in enumerate(zip(ours, paper)):
        ax.text(xi - w / 2, a, f"{a:.4g}", ha="center", va="bottom", fontsize=7)
        ax.text(xi + w / 2, b, f"{b:.4g}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, names)
    ax.set_ylabel(unit)
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    if path:
        save(fig, path)
    return fig
