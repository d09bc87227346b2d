"""Reading TOML files with one clear error per failure (shared by problem and study files)."""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from pathlib import Path


def read_toml(path, what: str = "file") -> dict:
    """Parse the TOML file ``path``. A missing file raises ``FileNotFoundError`` naming it as a
    ``what`` file; bad TOML or a non-text file raises ``ValueError`` prefixed with the file name."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} file {str(path)!r} not found")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path.name}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path.name}: not a text (UTF-8) file") from None


def load_toml(path, what: str, build: Callable):
    """``build(spec, path)`` of the parsed TOML file ``path`` (a ``what`` file); a ``ValueError``
    from the build is prefixed with the file name, as those of ``read_toml``."""
    path = Path(path)
    spec = read_toml(path, what)
    try:
        return build(spec, path)
    except ValueError as exc:
        raise ValueError(f"{path.name}: {exc}") from None
