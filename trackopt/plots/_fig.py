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


def heading_axis(ax, t, heading, *, style="C2-", lw=0.8, fontsize=8, loc="upper right"):
    """A twin axis with the heading on the slope (deg from the uphill fall line) over t, and both
    axes' legends."""
    import numpy as np

    ax2 = ax.twinx()
    ax2.plot(t, np.degrees(heading), style, lw=lw, label="heading on slope (deg)")
    ax2.set_ylabel("heading from uphill (deg)")
    ax.legend(fontsize=fontsize, loc="upper left")
    ax2.legend(fontsize=fontsize, loc=loc)
    return ax2
