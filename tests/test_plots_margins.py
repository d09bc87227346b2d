"""The margin colour scale of the result plot: it includes the real margins, the broken (negative)
ones in reds. The plot of an infeasible start (margin -0.138) had a colour bar from 0 to 0.001."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import trackopt as t
from trackopt.plots._fig import MARGIN_SCALE_MIN, margin_colours

ROOT = Path(__file__).resolve().parents[1]


def _rgb(cmap, norm, v):
    return np.asarray(cmap(norm(v)))[:3]


def test_held_margins_keep_the_viridis_scale_from_zero():
    cmap, norm = margin_colours([0.0, 0.05, 0.2, np.nan])
    assert (norm.vmin, norm.vmax) == (0.0, 0.2)
    assert np.allclose(cmap(norm(0.2)), cmap(1.0))
    cmap, norm = margin_colours([0.0, 0.0])           # no room at all: a scale that is not empty
    assert norm.vmax == MARGIN_SCALE_MIN


@pytest.mark.parametrize("values", [[-0.138] * 5, [-0.3, -0.01, 0.0, 0.4], [-1e-4, 2e-4]])
def test_broken_margins_are_on_the_scale_in_reds(values):
    cmap, norm = margin_colours(values + [np.nan])
    assert norm.vmin == pytest.approx(min(values)) and norm.vmax >= max(max(values), 0.0)
    for v in values:
        assert 0.0 <= float(norm(v)) <= 1.0
        r, g, b = _rgb(cmap, norm, v)
        if v < 0:
            assert r > g + 0.2 and r > b + 0.2, (v, r, g, b)       # red, told apart from viridis
    r, g, b = _rgb(cmap, norm, 0.0)                   # 0 and above: viridis, not red
    assert not (r > g + 0.2 and r > b + 0.2)
    assert np.allclose(_rgb(cmap, norm, np.nan), 0.6)  # NaN margins grey


def test_the_plot_of_an_infeasible_start_shows_its_margin(tmp_path):
    r = t.solve(t.load_problem(ROOT / "problems" / "impossible_climb.toml"))
    assert r.status == "infeasible" and r.worst_margin < -0.1
    fig = r.plot(tmp_path / "x.png")
    from matplotlib.collections import PathCollection

    sc = [c for c in fig.axes[0].collections if isinstance(c, PathCollection)
          and c.get_array() is not None]
    assert len(sc) == 1, sc                           # the path, coloured by its worst margin
    assert sc[0].norm.vmin == pytest.approx(r.worst_margin)
    assert (tmp_path / "x.png").stat().st_size > 1000
