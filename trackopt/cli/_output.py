"""Shared output helpers of the CLI commands.

Conventions: ``--json -`` writes only JSON to stdout, and every other line the command prints goes
to stderr (``main`` redirects them with ``messages_to_stderr``), so ``trackopt solve --json - | jq``
works. Output paths are checked before any work is done: a ``--plot`` name without an extension
gets ``.png`` (and the command says the name it wrote), an unknown image format or a missing
folder is bad input (exit 2) before a long solve rather than after it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys

#: The real stdout while a command's messages are redirected to stderr (``--json -``).
_json_stdout = None


@contextlib.contextmanager
def messages_to_stderr(enabled: bool):
    """While active (and ``enabled``), ``print`` goes to stderr and ``write_json(..., "-")`` /
    ``write_text(..., "-")`` to the real stdout."""
    global _json_stdout
    if not enabled:
        yield
        return
    _json_stdout = sys.stdout
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        _json_stdout = None


def write_text(target: str, text: str) -> None:
    """Write ``text`` to the file ``target``, or to stdout when ``target`` is ``-``."""
    if target == "-":
        stream = _json_stdout if _json_stdout is not None else sys.stdout
        stream.write(text + "\n")
        stream.flush()
        return
    with open(target, "w") as fh:
        fh.write(text + "\n")


def _finite(data):
    """``data`` with every non-finite float (NaN, +-inf) replaced by None: JSON has no literal for
    them (``json.dumps`` wrote ``Infinity``, which strict parsers and ``jq`` refuse; ``trackopt
    turn --json`` held one for the straight-running start of every continuation history), and
    ``Result.to_json`` writes null there too."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    return data


def write_json(target: str, data, indent: int = 1) -> None:
    """Write ``data`` as JSON to the file ``target``, or to stdout when ``target`` is ``-``;
    NaN and infinities become null."""
    write_text(target, json.dumps(_finite(data), indent=indent, allow_nan=False))


def _check_folder(path: str, flag: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"{flag} {path}: the folder {folder!r} does not exist")
    if os.path.isdir(path):
        raise ValueError(f"{flag} {path}: is a folder; give a file name")


def output_path(path: str | None, flag: str) -> str | None:
    """Check a ``--json``/``--csv`` target before the work starts; returns it unchanged
    (``-`` and None pass)."""
    if path is None or path == "-":
        return path
    _check_folder(path, flag)
    return path


def plot_path(path: str | None, flag: str = "--plot") -> str | None:
    """The file a ``--plot`` argument names: ``.png`` appended when it has no extension (so
    ``--plot out`` writes ``out.png``, also when ``out`` is a folder); an extension matplotlib
    cannot write, or a missing folder, is bad input."""
    if path is None:
        return None
    root, ext = os.path.splitext(path)
    if not ext or os.path.isdir(path):
        path = path.rstrip("/\\" + os.sep) + ".png"
        ext = ".png"
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    if ext[1:].lower() not in formats:
        raise ValueError(f"{flag} {path}: unknown image format {ext!r} (accepted: "
                         f"{', '.join('.' + k for k in sorted(formats))})")
    _check_folder(path, flag)
    return path


def write_result_outputs(args, result, rows: str = "trajectory") -> None:
    """The ``--json``, ``--csv`` and ``--plot`` outputs of a command that returns a ``Result``
    (``solve``, ``drive``), each announced by one line; ``rows`` names what the CSV holds."""
    if getattr(args, "json", None):
        write_text(args.json, result.to_json())
        if args.json != "-":
            print(f"result written to {args.json}")
    if getattr(args, "csv", None):
        result.to_csv(args.csv)
        print(f"{rows} written to {args.csv}")
    if getattr(args, "plot", None):
        result.plot(args.plot)
        print(f"plot written to {args.plot}")
