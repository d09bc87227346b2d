"""Small problems the tests share: one builder instead of the same TOML or Problem in every file.

``plane_climb()`` is a climb of Tang's 20 t vehicle on dry sand up a plane, from (0, 0) heading
north at 1 m/s to (0, ``goal_y``): a few seconds to solve at its default 20 intervals.
``DRIVE_PLANE`` is the head of a fixed-path (``trackopt drive``) problem file on a 5-degree plane,
its ``[limits]`` table last (append limits, then a ``[path]`` table). ``curved_traverse()`` is a
``Problem`` across a 15-degree dry-sand plane.
"""

import math

DRIVE_PLANE = """
name = "drive_test"
[vehicle]
preset = "tang2017"
[soil]
preset = "dry_sand"
[terrain]
type = "plane"
slope_deg = 5.0
[start]
speed = 0.0
[objective]
type = "time"
[limits]
max_speed = 2.0
max_accel = 0.5
"""


def curved_traverse(intervals, **solver):
    """A 15-degree dry-sand plane: start along the contour, end 40 m across and 10 m up."""
    import trackopt
    from trackopt import Goal, Limits, Pose, Problem, SolverOptions

    return Problem(trackopt.vehicles["tang2017"], trackopt.soils["dry_sand"],
                   trackopt.Plane(math.radians(15.0)), Pose(0.0, 0.0, 0.0, 1.0),
                   Goal(40.0, 10.0, speed=1.0), limits=Limits(max_speed=2.0, traction_margin=0.9),
                   solver=SolverOptions(intervals=intervals, **solver))


def plane_climb(*, slope_deg: float = 10.0, goal_y: float = 40.0, goal_speed: float | None = 1.0,
                objective: str | None = "energy", limits: bool = True, intervals: int = 20,
                name: str | None = None) -> str:
    """The problem file's text; ``None`` leaves a key (or the ``[objective]`` table) out,
    ``limits=False`` the ``[limits]`` table (traction margin 0.9, speed cap 2 m/s)."""
    lines = [""] + ([f'name = "{name}"'] if name else [])
    lines += ["[vehicle]", 'preset = "tang2017"', "[soil]", 'preset = "dry_sand"',
              "[terrain]", 'type = "plane"', f"slope_deg = {slope_deg!r}",
              "[start]", "x = 0.0", "y = 0.0", "yaw_deg = 90.0", "speed = 1.0",
              "[goal]", "x = 0.0", f"y = {goal_y!r}"]
    if goal_speed is not None:
        lines.append(f"speed = {goal_speed!r}")
    if objective is not None:
        lines += ["[objective]", f'type = "{objective}"']
    if limits:
        lines += ["[limits]", "traction_margin = 0.9", "max_speed = 2.0"]
    lines += ["[solver]", f"intervals = {intervals}"]
    return "\n".join(lines) + "\n"


#: The small study of tests/test_studies.py and tests/test_study_second_pass.py: 2 soils x 4
#: slopes = 8 cases of a 16-interval climb; 40 deg is steeper than dry sand can carry anywhere
#: (infeasible).
STUDY_BASE = {
    "vehicle": {"preset": "tang2017"}, "soil": {"preset": "dry_sand"},
    "terrain": {"type": "plane", "slope_deg": 5.0},
    "start": {"x": 0.0, "y": 0.0, "yaw_deg": 90.0, "speed": 1.0}, "goal": {"x": 0.0, "y": 40.0},
    "objective": {"type": "energy"}, "solver": {"intervals": 16},
}
STUDY_GRID = {"soil.preset": ["dry_sand", "sandy_loam"], "terrain.slope_deg": [3.0, 6.0, 9.0, 40.0]}


def small_study(**run):
    """The small study (``STUDY_BASE`` x ``STUDY_GRID``) with these ``[run]`` options."""
    from trackopt.studies import study_from_dict

    return study_from_dict({"name": "small", "problem": STUDY_BASE, "grid": STUDY_GRID, "run": run})
