"""Output files named on the command line, checked before a command moves the arm or works."""

from __future__ import annotations

import os
from pathlib import Path


def check_writable(option: str, path: str | Path | None) -> None:
    """ValueError if the file an option names cannot be written: a folder in its place, or no
    folder that could hold it (the missing folders are made when it is written). Checked first,
    so that a bad path stops the command before the arm moves or the work is done."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        raise ValueError(f"{option} {path}: is a folder, not a file")
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent  # the folders missing are made when the file is written
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: cannot write in {folder}")
