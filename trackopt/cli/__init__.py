"""Command-line interface: ``trackopt <command> ...``.

Each command lives in its own module in this package exposing ``register(subparsers)`` (found
automatically: adding a module adds a command); ``args.run(args)`` returns the exit code.
Exit codes: 0 success, 1 infeasible/failed, 2 bad input.
Bad input (``ValueError``, ``KeyError`` from presets, ``FileNotFoundError``) becomes one line on
stderr and exit code 2, never a traceback; a ``KeyError`` without a message text is a bug inside
trackopt and is raised as one.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

#: Commands listed first, in this order; any other command module follows alphabetically.
_ORDER = ["solve", "drive", "check", "forces", "turn", "map", "sweep", "report", "presets"]


def _command_modules() -> list[str]:
    import pkgutil

    found = [m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")]
    return sorted(found, key=lambda n: (_ORDER.index(n) if n in _ORDER else len(_ORDER), n))


class InputError(ValueError):
    """Bad input from the command line or a problem file (exit code 2)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="trackopt",
        description="Tracked-vehicle force models and optimal traverses on slopes and soft soil.")
    from .. import __version__
    parser.add_argument("--version", action="version", version=f"trackopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _command_modules():
        try:
            mod = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:  # a command whose optional dependency is missing
            if exc.name and exc.name.startswith("trackopt"):
                raise
            continue
        mod.register(sub)
    return parser


def _prepare_outputs(args) -> None:
    """Check the output arguments every command shares before any work is done (``--plot`` gets
    ``.png`` when it has no extension; a missing folder is bad input now, not after a solve)."""
    from ._output import output_path, plot_path

    if getattr(args, "plot", None):
        args.plot = plot_path(args.plot)
    for flag in ("json", "csv"):
        if getattr(args, flag, None):
            setattr(args, flag, output_path(getattr(args, flag), f"--{flag}"))


def _quiet_stdout() -> None:
    """After a broken pipe (``trackopt turn | head -3``): point stdout at /dev/null so that the
    interpreter's final flush does not print a second error."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover - stdout without a file descriptor
        pass


def main(argv=None) -> int:
    try:
        return _main(argv)
    except BrokenPipeError:
        # the reader went away (a pager or `head` closed the pipe): nothing more to say to it
        _quiet_stdout()
        return 0


def _main(argv=None) -> int:
    from ._output import messages_to_stderr

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        sys.stdout.flush()
        return 2
    from ..progress import for_terminal, reporting

    try:
        _prepare_outputs(args)
        # progress of long jobs on stderr when it is a terminal (--quiet: none)
        with reporting(for_terminal(quiet=getattr(args, "quiet", False))), \
                messages_to_stderr(getattr(args, "json", None) == "-"):
            code = int(args.run(args) or 0)
            sys.stdout.flush()
        return code
    except BrokenPipeError:
        raise
    except (ValueError, KeyError, FileNotFoundError, IsADirectoryError) as exc:
        if isinstance(exc, KeyError) and not (exc.args and isinstance(exc.args[0], str)):
            # a lookup that failed inside trackopt, not a preset name: KeyError(None) from the
            # status text of a NaN iterate printed "trackopt solve: error: None" as bad input
            raise
        msg = exc.args[0] if isinstance(exc, KeyError) else str(exc)
        print(f"trackopt {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"trackopt {args.command}: error: the input is nested too deeply (arrays or tables "
              "inside each other past Python's recursion limit)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
