"""Shared output helpers of the CLI commands."""

from __future__ import annotations

import json


def write_json(target: str, data, indent: int = 1) -> None:
    """Write ``data`` as JSON to the file ``target``, or to stdout when ``target`` is ``-``."""
    text = json.dumps(data, indent=indent)
    if target == "-":
        print(text)
        return
    with open(target, "w") as fh:
        fh.write(text + "\n")
