"""Output paths checked before anything runs: a report file or a results folder that could not be written is refused
in one line naming the option and the true cause, not found after the work is done."""

from __future__ import annotations

import os
from pathlib import Path


def unwritable(path: Path, *, folder: bool) -> str | None:
    """Why ``path`` (a file to write, or with ``folder`` a folder to create and fill) cannot be written, None when it can:
    an ancestor that is a file, an existing path of the other kind, or the nearest existing folder not writable."""
    path = Path(path)
    if path.exists():
        if folder and not path.is_dir():
            return f"{path} is a file, not a folder"
        if not folder and path.is_dir():
            return f"{path} is a folder, expected a file"
        target = path if folder else path.parent
        return None if os.access(target, os.W_OK | os.X_OK) else f"no permission to write in {target}"
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if parent.exists() and not parent.is_dir():
        return f"{parent} is a file, not a folder"
    return None if os.access(parent, os.W_OK | os.X_OK) else f"no permission to write in {parent}"


__all__ = ["unwritable"]
