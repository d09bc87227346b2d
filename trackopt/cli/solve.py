"""``trackopt solve [PROBLEM.toml]``: solve a traverse problem file and print a short summary.

Without a file it solves the shipped default problem (``trackopt/data/gentle_climb.toml``: a
20 t tracked vehicle climbing 100 m up a 10-degree dry-sand slope at minimum energy).
Exit code 0 when optimal, 1 when infeasible or failed (the sentence says which limit), 2 on bad
input.
"""

from __future__ import annotations

from importlib import resources


def default_problem_path():
    """Path of the shipped default problem file."""
    return resources.files("trackopt") / "data" / "gentle_climb.toml"


def register(sub):
    p = sub.add_parser("solve", help="solve a traverse problem file (minimum energy / time)",
                       description="Solve a TOML problem file (see problems/*.toml) with direct "
                                   "collocation and IPOPT; print status, energy, duration, the worst "
                                   "margin and the solve time.")
    p.add_argument("problem", nargs="?", help="problem file (default: the shipped gentle climb)")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON ('-': to stdout, the "
                   "summary then goes to stderr)")
    p.add_argument("--csv", metavar="OUT", help="write the trajectory as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="draw path, forces, speed and power (.png added "
                   "when the name has no extension)")
    p.add_argument("--intervals", type=int, help="override solver.intervals")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..pipeline import solve
    from ._output import write_result_outputs
    from ._problem import load_problem_file

    path = args.problem or str(default_problem_path())
    problem = load_problem_file(path)
    if args.intervals is not None:
        from ..problem import MAX_INTERVALS

        if not 2 <= args.intervals <= MAX_INTERVALS:
            raise ValueError(f"--intervals = {args.intervals} is out of range; accepted range "
                             f"[2, {MAX_INTERVALS}]")
        problem = problem.with_options(intervals=args.intervals)
    result = solve(problem)
    print(f"trackopt solve: {problem.name}" + (f" ({problem.description})" if problem.description else ""))
    print(result.summary())
    if result.seed_path:
        sp = result.seed_path
        if sp.get("space") == "lattice":
            print(f"seed: lattice search, {sp.get('plan_time', 0.0):.2f} s, planning cost "
                  f"{sp.get('cost', 0.0):.4g}")
        else:
            print(f"seed: OMPL {sp.get('planner')} in {sp.get('space')} space, "
                  f"{sp.get('plan_time', 0.0):.2f} s, rng_seed {sp.get('rng_seed')}")
    if result.seed_note:
        print(f"seed: {result.seed_note}")
    write_result_outputs(args, result)
    return 0 if result.status == "optimal" else 1
