"""A headless matplotlib figure without pyplot (no global state, no display)."""

from __future__ import annotations


def new_figure(nrows=1, ncols=1, figsize=(8, 5), **kw):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def save(fig, path, dpi=120):
    fig.savefig(path, dpi=dpi)
    return path


#: Share of the colour map below zero where the margins are broken (``margin_colours``), and how
#: far into the red map it runs (from dark red at the most broken margin towards white at 0; 0.75
#: stops at a light red that is still told apart from viridis's dark purple at a margin of 0).
BROKEN_RED_SPAN = 0.75
#: Upper end of the margin colour scale when no margin is above it (per weight): a trajectory
#: holding every limit with no room gets a scale that is not empty.
MARGIN_SCALE_MIN = 1e-3


def margin_colours(values):
    """(cmap, norm) of a colour scale of limit margins (per weight) that includes every finite
    one: viridis from 0 up to the largest (at least ``MARGIN_SCALE_MIN``), and, when a margin is
    negative (a limit broken), reds from the most negative up to 0, the two halves meeting at 0;
    NaN margins grey. (The scale ran from 0 to 1e-3 for an infeasible start whose margin was
    -0.138: every point was drawn as "0".)"""
    import matplotlib as mpl
    import numpy as np
    from matplotlib.colors import ListedColormap, Normalize, TwoSlopeNorm

    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    hi = max(float(v.max()) if v.size else 0.0, MARGIN_SCALE_MIN)
    lo = float(v.min()) if v.size else 0.0
    held = mpl.colormaps["viridis"]
    if lo >= 0.0:
        cmap, norm = held.copy(), Normalize(vmin=0.0, vmax=hi)
    else:
        n = 128
        broken = mpl.colormaps["Reds_r"](np.linspace(0.0, BROKEN_RED_SPAN, n))
        cmap = ListedColormap(np.vstack([broken, held(np.linspace(0.0, 1.0, n))]), name="margins")
        norm = TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=hi)
    return cmap.with_extremes(bad="0.6"), norm


def terrain_contours(ax, problem, x, y, *, pad=0.1, n=60, levels=12, color="0.6"):
    """Elevation contours of ``problem.terrain`` around the path (x, y), labelled in m."""
    import numpy as np

    if problem is None or not len(x):
        return
    p = pad * max(np.ptp(x), np.ptp(y), 1.0)
    X, Y = np.meshgrid(np.linspace(x.min() - p, x.max() + p, n), np.linspace(y.min() - p, y.max() + p, n))
    Z = np.asarray(problem.terrain.elevation(X, Y), dtype=float) + 0 * X
    cs = ax.contour(X, Y, Z, levels=levels, colors=color, linewidths=0.7)
    ax.clabel(cs, fontsize=7, fmt="%.0f m")


def twin_axis(ax, t, values, *, label, ylabel, style="k:", lw=1.5, fontsize=8, loc="lower right"):
    """A twin y axis with ``values`` over t, and both axes' legends."""
    ax2 = ax.twinx()
    ax2.plot(t, values, style, lw=lw, label=label)
    ax2.set_ylabel(ylabel)
    ax.legend(fontsize=fontsize, loc="upper left")
    ax2.legend(fontsize=fontsize, loc=loc)
    return ax2


def heading_axis(ax, t, heading, *, style="C2-", lw=0.8, fontsize=8, loc="upper right"):
    """``twin_axis`` of the heading on the slope (deg from the uphill fall line)."""
    import numpy as np

    return twin_axis(ax, t, np.degrees(heading), label="heading on slope (deg)",
                     ylabel="heading from uphill (deg)", style=style, lw=lw, fontsize=fontsize, loc=loc)


def finish(fig, axes, path):
    """Grid on every axis; saved to ``path`` when given; returns the figure."""
    for a in axes.ravel():
        a.grid(True, alpha=0.3)
    if path:
        save(fig, path)
    return fig
