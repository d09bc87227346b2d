"""Reading and writing trackopt's files: problem files (TOML, ``problem_file``)."""

from .problem_file import load_problem, problem_from_dict

__all__ = ["load_problem", "problem_from_dict"]
