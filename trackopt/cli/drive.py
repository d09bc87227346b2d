"""``trackopt drive PROBLEM.toml [--path route.gpx]``: drive a fixed path as fast (or as cheaply)
as the limits allow; print duration, energy, the worst margin and where, or where and why the
path cannot be driven.

The problem file gives the vehicle, soil, terrain, limits, objective and start speed; its
``[path]`` table (or ``--path``) the route (``trackopt.io.routes``). Exit code 0 when driven, 1
when infeasible or failed (the sentence names the stretch and the limit), 2 on bad input.
"""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("drive", help="drive a fixed path (route file or [path]) at minimum time "
                                     "or energy",
                       description="Optimise the speed profile along a fixed path under the same "
                                   "limits as the free-path solve; print duration, energy and the "
                                   "worst margin, or the first stretch that cannot be driven.")
    p.add_argument("problem", help="problem file (vehicle, soil, terrain, limits, [path])")
    p.add_argument("--path", metavar="ROUTE", help="route file (.gpx, .geojson, .csv) replacing "
                                                   "the problem's [path]")
    p.add_argument("--objective", choices=("time", "energy", "weighted"),
                   help="override objective.type")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--csv", metavar="OUT", help="write the profile as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="draw the path over the terrain coloured by "
                                                     "speed, speed against its limit, forces")
    p.add_argument("--quiet", action="store_true",
                   help="no progress on stderr")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..io.drive_file import load_drive_problem
    from ._output import write_result_outputs
    from ..solvers.drive import drive_path

    problem, path = load_drive_problem(args.problem, route=args.path)
    result = drive_path(problem, path, objective=args.objective)
    print(f"trackopt drive: {problem.name}" + (f" ({problem.description})" if problem.description
                                                else ""))
    print(result.summary())
    write_result_outputs(args, result, rows="profile")
    return 0 if result.status == "optimal" else 1
