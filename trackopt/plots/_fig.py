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
