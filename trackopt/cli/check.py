"""``trackopt check PROBLEM.toml``: validate a problem file without solving it (exit 0 valid,
2 invalid with one line naming the key); also reports whether the start and goal states can be
held and whether the problem is hopeless (a climb no heading can hold)."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("check", help="validate a problem file without solving it")
    p.add_argument("problem", help="problem file")
    p.set_defaults(run=run)


def run(args) -> int:
    import math

    from ._problem import load_problem_file
    from ..solvers.feasibility import hopeless

    problem = load_problem_file(args.problem)
    st, gl = problem.start, problem.goal
    print(f"{args.problem}: valid problem {problem.name!r}: {problem.vehicle.name} on "
          f"{problem.soil.name}, start ({st.x:g}, {st.y:g}) m -> goal ({gl.x:g}, {gl.y:g}) m, "
          f"objective {problem.objective.type}, {problem.solver.intervals} intervals, start slope "
          f"{math.degrees(float(problem.terrain.slope(st.x, st.y))):.1f} deg")
    why = hopeless(problem)
    if why:
        print(f"note: this problem is infeasible before solving: {why}")
    return 0
