"""Reading TOML files with one clear error per failure (shared by problem and study files)."""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from pathlib import Path


def read_toml(path, what: str = "file") -> dict:
    """Parse the TOML file ``path``. A missing file raises ``FileNotFoundError`` naming it as a
    ``what`` file (``IsADirectoryError`` for a folder); bad TOML, a non-text file or nesting past
    the parser's recursion limit raises ``ValueError`` prefixed with the file name. A UTF-8
    byte-order mark is skipped."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{what} file {str(path)!r} is a folder, not a file")
    if not path.is_file():
        raise FileNotFoundError(f"{what} file {str(path)!r} not found")
    try:
        # utf-8-sig: a byte-order mark (as some Windows editors write) is not part of the TOML
        return tomllib.loads(path.read_bytes().decode("utf-8-sig"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path.name}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path.name}: not a text (UTF-8) file") from None
    except RecursionError:
        raise ValueError(f"{path.name}: nested too deeply (arrays or tables inside each other "
                         "past the parser's recursion limit)") from None


def load_toml(path, what: str, build: Callable):
    """``build(spec, path)`` of the parsed TOML file ``path`` (a ``what`` file); a ``ValueError``
    from the build is prefixed with the file name, as those of ``read_toml``."""
    path = Path(path)
    spec = read_toml(path, what)
    try:
        return build(spec, path)
    except ValueError as exc:
        raise ValueError(f"{path.name}: {exc}") from None
    except FileNotFoundError as exc:  # a file the spec names (terrain.path)
        raise FileNotFoundError(f"{path.name}: {exc}") from None
