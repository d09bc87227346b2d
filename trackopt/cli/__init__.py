"""Command-line interface: ``trackopt <command> ...``.

Each command lives in its own module in this package exposing ``register(subparsers)`` (found
automatically: adding a module adds a command); ``args.run(args)`` returns the exit code.
Exit codes: 0 success, 1 infeasible/failed, 2 bad input.
Bad input (``ValueError``, ``KeyError`` from presets, ``FileNotFoundError``) becomes one line on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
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


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    from ..progress import for_terminal, reporting

    try:
        # progress of long jobs on stderr when it is a terminal (--quiet: none)
        with reporting(for_terminal(quiet=getattr(args, "quiet", False))):
            return int(args.run(args) or 0)
    except (ValueError, KeyError, FileNotFoundError, IsADirectoryError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        print(f"trackopt {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
