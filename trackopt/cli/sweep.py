"""``trackopt sweep STUDY.toml --out DIR``: solve every case of a study on a Dask cluster."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser("sweep", help="solve a study (grid/list/sample over problem keys) on Dask",
                       description="Solve every case of a study file on a local Dask cluster sized "
                                   "to the machine (or --scheduler ADDRESS, or --serial). Finished "
                                   "cases are kept in DIR/cases/, so running again resumes.")
    p.add_argument("study", help="study TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask scheduler")
    p.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    p.add_argument("--serial", action="store_true", help="solve in this process, no Dask")
    p.add_argument("--max-cases", type=int, help="stop after this many new solves (resume later)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..studies import load_study, run_study
    from ..studies.report import summarise

    if args.workers is not None and not 1 <= args.workers <= 512:
        raise ValueError(f"--workers = {args.workers} is out of range; accepted range [1, 512]")
    if args.max_cases is not None and args.max_cases < 0:
        raise ValueError(f"--max-cases = {args.max_cases} must be >= 0")
    try:
        study = load_study(args.study)
    except ValueError:
        _problem_file_hint(args.study)
        raise
    try:
        rows = run_study(study, args.out, scheduler=args.scheduler, workers=args.workers,
                         serial=args.serial, progress=not (args.no_progress or args.quiet),
                         max_cases=args.max_cases)
    except OSError as exc:
        # an unreachable scheduler: Dask's "Timed out trying to connect to ..." was a traceback
        if args.scheduler and not args.serial and "connect" in str(exc):
            raise ValueError(f"--scheduler {args.scheduler}: {exc} (is a Dask scheduler running "
                             "there? without --scheduler a local cluster is started)") from None
        raise
    total = len(study.cases())
    print(f"{study.name}: {summarise(rows, study.varied)}")
    if len(rows) < total:
        print(f"{total - len(rows)} cases not yet solved: run the same command again to resume")
    print(f"results: {args.out}/results.csv")
    return 0


def _problem_file_hint(path) -> None:
    """A problem file handed to ``sweep`` says to run it with ``trackopt solve`` (or to write a
    study with it as ``base``) instead of listing its tables as unknown keys."""
    from pathlib import Path

    from ..io.toml import read_toml

    try:
        keys = set(read_toml(path, "study"))
    except (ValueError, OSError):
        return
    if {"vehicle", "start", "goal"} <= keys or {"terrain", "start"} <= keys:
        raise ValueError(f"{Path(path).name}: this is a problem file, not a study file: solve it "
                         f"with 'trackopt solve {path}', or vary it with a study whose base = "
                         f"\"{Path(path).name}\"") from None
