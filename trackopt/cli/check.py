"""``trackopt check PROBLEM.toml``: validate a problem file without solving it (exit 0 valid,
2 invalid with one line naming the key); also reports whether the start and goal states can be
held and whether the problem is hopeless (a climb no heading can hold); a ``[path]`` table is read
as ``trackopt drive`` reads it."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("check", help="validate a problem file without solving it",
                       description="Validate a problem file (and its [path] table, if any) without "
                                   "solving it: one line naming the key, the value and the accepted "
                                   "range, exit code 2, when anything is wrong; else a summary, and "
                                   "a note when the problem is infeasible before solving.")
    p.add_argument("problem", help="problem file")
    p.set_defaults(run=run)


def run(args) -> int:
    import math

    from ._problem import load_problem_file
    from ..solvers.feasibility import hopeless

    problem = load_problem_file(args.problem)
    path = None
    if _has_path(args.problem):   # the fixed path that trackopt drive reads, validated too
        from ..io.drive_file import load_drive_problem

        _, path = load_drive_problem(args.problem)
    st, gl = problem.start, problem.goal
    print(f"{args.problem}: valid problem {problem.name!r}: {problem.vehicle.name} on "
          f"{problem.soil.name}, start ({st.x:g}, {st.y:g}) m -> goal ({gl.x:g}, {gl.y:g}) m, "
          f"objective {problem.objective.type}, {problem.solver.intervals} intervals, start slope "
          f"{math.degrees(float(problem.terrain.slope(st.x, st.y))):.1f} deg")
    if path is not None:
        print(path.describe())
    why = hopeless(problem)
    if why:
        print(f"note: this problem is infeasible before solving: {why}")
    return 0


def _has_path(file) -> bool:
    """Whether the problem file has a [path] table. A [path] whose start and goal are given in the
    file was not read by ``load_problem``: ``trackopt check`` passed a path of one point that
    ``trackopt drive`` then refused."""
    from ..io.toml import read_toml

    return "path" in read_toml(file, "problem")
