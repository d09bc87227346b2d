"""Loading the problem file a command names, with the hints a command-line user needs."""

from __future__ import annotations

from pathlib import Path

#: Top-level keys of a study file that a problem file never has.
STUDY_KEYS = ("base", "grid", "list", "sample", "run")


def load_problem_file(path):
    """``trackopt.io.problem_file.load_problem``, except that a study file handed to a problem
    command says to run it with ``trackopt sweep`` instead of naming its first unknown key."""
    from ..io.problem_file import load_problem
    from ..io.toml import read_toml

    try:
        return load_problem(path)
    except ValueError:
        try:
            keys = set(read_toml(path, "problem"))
        except (ValueError, OSError, RecursionError):
            keys = set()
        study = [k for k in STUDY_KEYS if k in keys]
        if study:
            raise ValueError(f"{Path(path).name}: this is a study file (it has "
                             f"{', '.join(study)}), not a problem file: run it with "
                             f"'trackopt sweep {path} --out DIR'") from None
        raise
