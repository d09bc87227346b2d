"""A drive problem file: a problem file with a fixed path (``[path]``, or a route file given
apart), read into the ``Problem`` and the ``trackopt.paths.Path`` that ``trackopt drive`` and
``trackopt.drive_path`` take (``trackopt.io.routes`` reads the route)."""

from __future__ import annotations

import os
from pathlib import Path as _FsPath

from .problem_file import problem_from_dict
from .routes import path_from_table, with_path_ends
from .toml import read_toml


def load_drive_problem(file, route=None):
    """(Problem, Path) of a problem file with a [path] table (or any problem file and a route
    file ``route``, which replaces its [path])."""
    fp = _FsPath(file)
    spec = read_toml(fp, "problem")
    if route is not None:
        spec = dict(spec)
        spec["path"] = {k: v for k, v in (spec.get("path") or {}).items()
                        if k in ("smoothing", "step", "n")}
        spec["path"]["file"] = os.path.abspath(os.fspath(route))
    if "path" not in spec:
        raise ValueError(f"{fp.name}: no [path] table; give one or a route with --path")
    try:
        spec = with_path_ends(spec, fp.parent)
        problem = problem_from_dict(spec, name=fp.stem, base_dir=fp.parent)
        path = path_from_table(spec["path"], problem.terrain, fp.parent)
    except (ValueError, FileNotFoundError) as exc:
        msg = str(exc)
        flagged = _route_error(msg, route)
        if flagged is not None:
            raise ValueError(flagged) from None
        if isinstance(exc, FileNotFoundError):
            raise
        raise ValueError(msg if msg.startswith(fp.name) else f"{fp.name}: {msg}") from None
    return problem, path


def _route_error(msg, route):
    """The error of the route given apart (``trackopt drive --path``), naming the flag: the route
    reader names the file alone ('nope.gpx: no such route file' under the problem file's name, as
    if the problem file were wrong); None for an error that is not the route's."""
    if route is None:
        return None
    full = os.path.abspath(os.fspath(route))
    for prefix in (full, os.path.basename(full)):
        if msg.startswith(prefix + ": "):
            return f"--path {os.fspath(route)}: {msg[len(prefix) + 2:]}"
    return None
