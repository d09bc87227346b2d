"""``trackopt report DIR [--plot OUT.png]``: summarise and draw a study's results."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("report", help="summarise and draw a study's results")
    p.add_argument("dir", help="the --out folder of trackopt sweep")
    p.add_argument("--plot", metavar="FILE", help="draw energy vs slope, feasibility map, trade-off")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..studies import read_results
    from ..studies.report import plot_study, study_title, summarise
    from ..studies.runner import COLUMNS

    rows = read_results(args.dir)
    missing = [k for k in ("status", "energy", "duration") if rows and k not in rows[0]]
    if missing:   # a CSV not written by trackopt sweep: the KeyError said only "status"
        raise ValueError(f"{args.dir}: results.csv has no {', '.join(missing)} column(s); it was "
                         "not written by trackopt sweep")
    varied = [k for k in (rows[0] if rows else {}) if k not in COLUMNS]
    print(summarise(rows, varied))
    head = "  ".join(f"{k:>18}" for k in varied) + f"  {'status':>10} {'energy kJ':>10} {'time s':>8}"
    print(head)
    for r in rows:
        e = "" if r.get("energy") is None else f"{r['energy'] / 1e3:10.1f}"
        d = "" if r.get("duration") is None else f"{r['duration']:8.1f}"
        print("  ".join(f"{str(r.get(k)):>18}" for k in varied) + f"  {r['status']:>10} {e:>10} {d:>8}")
    if args.plot:
        title, objective = study_title(args.dir)
        plot_study(rows, varied, path=args.plot, title=title, objective=objective)
        print(f"plot written to {args.plot}")
    return 0
