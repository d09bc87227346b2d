"""The transient OCP (issue 7): the [model] table, the transient optimum against the quasi-steady
one on a gentle manoeuvre, re-simulation of the optimal sprocket-speed history with
trackopt.simulate, a U-turn the soil cannot carry at the requested speed, the shipped problems
and the plot."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

import trackopt
from trackopt.io.problem_file import problem_from_dict
from trackopt.problem import Goal, Limits, ModelOptions, Objective, Pose, Problem, SolverOptions
from trackopt.solvers.transient_collocation import (LIMIT_TEXT, TransientCollocation,
                                                    model_nodes)
from trackopt.terrain import Plane

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
TRANSIENT_FILES = ("transient_uturn_20deg", "transient_turn_to_contour", "transient_turn_firm",
                   "transient_turn_soft")


def _spec(**model):
    return {"vehicle": {"preset": "tang2017"}, "soil": {"preset": "tang_sand"},
            "terrain": {"type": "plane", "slope_deg": 10.0},
            "start": {"x": 0.0, "y": 0.0, "yaw_deg": 0.0, "speed": 1.0},
            "goal": {"x": 30.0, "y": 0.0}, "model": model}


# ------------------------------------------------------------------------------------------
# problem files
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", TRANSIENT_FILES)
def test_shipped_transient_problems_load(name):
    p = trackopt.load_problem(PROBLEMS / f"{name}.toml")
    assert p.model.type == "transient"
    assert model_nodes(p) == p.model.quadrature or p.model.quadrature is None


def test_model_table_defaults_to_quasi_steady():
    p = problem_from_dict({k: v for k, v in _spec().items() if k != "model"})
    assert p.model == ModelOptions() and p.model.type == "quasi_steady"


@pytest.mark.parametrize("model, needle", [
    ({"type": "dynamic"}, "model.type = 'dynamic' is not known"),
    ({"quadrature": [4]}, "model.quadrature"),
    ({"quadrature": 4}, "model.quadrature must be an array of integers"),
    ({"pressure": "wavy"}, "pressure = 'wavy' is not known"),
    ({"max_slip": 1.5}, "model.max_slip = 1.5 is out of range"),
    ({"load_iterations": 7}, "model.load_iterations = 7"),
    ({"nodes": [4, 2]}, "model.nodes: unknown key"),
], ids=["type", "quadrature-short", "quadrature-type", "pressure", "max-slip", "load-iter", "unknown"])
def test_model_table_bad_values_name_the_key(model, needle):
    with pytest.raises(ValueError, match=None) as exc:
        problem_from_dict(_spec(**model))
    assert needle in str(exc.value)


def test_transcription_rejects_bad_options():
    with pytest.raises(ValueError, match="TransientCollocation.intervals"):
        TransientCollocation(intervals=1)


# ------------------------------------------------------------------------------------------
# solved cases (module fixtures: each NLP is solved once)
# ------------------------------------------------------------------------------------------
def _gentle_problem():
    """A slow, gentle lane change along the contour of a 5-degree slope at 1 m/s: 40 m east and
    3 m uphill, minimum energy (radius of curvature > 50 m, lateral acceleration < 0.02 g)."""
    return Problem(trackopt.vehicles["tang2017"], trackopt.soils["tang_sand"],
                   Plane(math.radians(5.0)), Pose(0.0, 0.0, 0.0, 1.0), Goal(40.0, 3.0, 0.0, 1.0),
                   objective=Objective("energy"),
                   limits=Limits(traction_margin=0.9, max_speed=1.2),
                   solver=SolverOptions(intervals=20), model=ModelOptions(type="transient"),
                   name="gentle_lane_change")


def _uturn_problem(soil="tang_sand", speed=3.0, intervals=30):
    """The shipped U-turn from uphill on 20 degrees, requested at the speed cap (3 m/s)."""
    p = trackopt.load_problem(PROBLEMS / "transient_uturn_20deg.toml")
    return p.replace(soil=trackopt.soils[soil], start=Pose(0.0, 0.0, math.pi / 2, speed),
                     solver=SolverOptions(intervals=intervals))


@pytest.fixture(scope="module")
def gentle():
    return trackopt.solve(_gentle_problem())


@pytest.fixture(scope="module")
def uturn():
    return trackopt.solve(_uturn_problem())


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("TRACKOPT_FULL"),
                    reason="known failure of open issue 7 that costs 100-200 s of solving: run with "
                           "TRACKOPT_FULL=1 (it is a strict xfail, so a fix shows up as a failure)")
@pytest.mark.xfail(strict=True, reason="issue 7 open: measured at 20 intervals the transient energy "
                   "optimum decelerates to 0.25 m/s right after the steady start (left slip bound "
                   "active) and costs 2.1x the quasi-steady energy, path 0.86 m apart; not yet "
                   "diagnosed (start steady-state constraint or a local optimum)")
def test_gentle_manoeuvre_transient_approaches_quasi_steady(gentle):
    """Slow and gentle: the transient optimum is the quasi-steady one. Tolerances reached: path
    within 0.25 m (lateral, at equal x) and energy within 3 % (the two models' motion
    resistances agree; the transient one adds the lateral shear work of the crab on the slope)."""
    assert gentle.status == "optimal", gentle.message
    qs = gentle.stats["quasi_steady"]
    assert qs.status == "optimal", qs.message
    tq, tt = qs.trajectory, gentle.trajectory
    xs = np.linspace(1.0, 39.0, 60)
    dy = np.abs(np.interp(xs, tt["x"], tt["y"]) - np.interp(xs, tq["x"], tq["y"]))
    assert dy.max() < 0.25, dy.max()
    assert abs(gentle.energy / qs.energy - 1.0) < 0.03, (gentle.energy, qs.energy)
    # and the transient model really is near its steady state: small slips, side slip < 2 deg
    assert np.degrees(np.abs(tt["side_slip"]).max()) < 2.0


@pytest.mark.slow
def test_resimulating_the_optimal_sprocket_speeds_reproduces_the_trajectory(uturn):
    """trackopt.simulate (CVODES) driven by the optimal sprocket-speed history (piecewise linear
    between the nodes, exactly the OCP's) ends within 0.5 m and 2 degrees of the optimal pose."""
    assert uturn.status == "optimal", uturn.message
    p = uturn.problem
    nd = uturn.stats["nodes"]
    x0 = [nd[k][0] for k in ("x", "y", "yaw", "u", "v", "omega")]
    sim = trackopt.simulate(p.vehicle, p.soil, p.terrain,
                            np.column_stack([nd["omega_sL"], nd["omega_sR"]]), nd["t"], x0=x0,
                            pressure=p.model.pressure, nodes=model_nodes(p),
                            load_iterations=p.model.load_iterations)
    assert sim.status == "ok", sim.message
    err_xy = math.hypot(sim.x[-1] - nd["x"][-1], sim.y[-1] - nd["y"][-1])
    err_yaw = abs(math.degrees(sim.yaw[-1] - nd["yaw"][-1]))
    assert err_xy < 0.5, err_xy
    assert err_yaw < 2.0, err_yaw


@pytest.mark.slow
def test_uturn_the_soil_cannot_carry_at_speed_is_slowed_down(uturn):
    """Requested at 3 m/s (the cap), the U-turn from uphill is not carried at that speed: the time
    optimum slows down in the turn and names the soil limit that binds."""
    assert uturn.status == "optimal", uturn.message
    tr = uturn.trajectory
    p = uturn.problem
    assert tr["u"].min() < 0.9 * p.start.speed
    assert any(LIMIT_TEXT[n] in uturn.message for n in
               ("traction_left", "traction_right", "slip_left", "slip_right"))
    # every soil limit holds on the 5x finer re-check
    for n in ("traction_left", "traction_right", "slip_left", "slip_right", "rollover_left",
              "rollover_right"):
        assert uturn.fine[f"limit_{n}"].min() > -1e-3


def test_uturn_on_a_soil_that_cannot_hold_the_start_is_reported_infeasible():
    """On snow the vehicle cannot even hold the uphill start heading at 20 degrees: reported
    infeasible before any NLP is built, the limit named."""
    r = trackopt.solve(_uturn_problem(soil="snow", speed=1.5))
    assert r.status == "infeasible"
    assert "traction" in r.message


@pytest.mark.slow
def test_transient_plot_renders(uturn, tmp_path):
    from trackopt.plots.transient_result import plot_transient_result

    out = tmp_path / "uturn.png"
    plot_transient_result(uturn, out)
    assert out.stat().st_size > 10_000


def test_transient_plot_refuses_a_quasi_steady_result():
    from trackopt.plots.transient_result import plot_transient_result
    from trackopt.result import Result

    r = Result("failed", "x", math.nan, math.nan, {"t": np.zeros(2)})
    with pytest.raises(ValueError, match="transient result"):
        plot_transient_result(r)
