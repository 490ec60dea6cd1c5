"""Where arborist keeps per-machine state: the simulated boards' flash, by USB serial number.

A real board keeps its calibration in its own flash across resets; the simulated board's flash
lives in a file so a simulated arm stays calibrated between runs, like the real one. The folder is
$ARBORIST_STATE_DIR, else $XDG_STATE_HOME/arborist, else ~/.local/state/arborist.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

STATE_ENV = "ARBORIST_STATE_DIR"
_SAFE = re.compile(r"[^A-Za-z0-9._-]")


def state_dir() -> Path:
    """The folder of arborist's machine state (not created here)."""
    env = os.environ.get(STATE_ENV)
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_STATE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".local" / "state"
    return base / "arborist"


def sim_flash_path(serial: str) -> Path:
    """The file holding the flash of the simulated board with this serial number."""
    return state_dir() / f"sim-{_SAFE.sub('_', serial)}.flash"


def load_sim_flash(serial: str) -> bytes | None:
    """The saved flash of simulated board `serial`, or None if it was never saved."""
    path = sim_flash_path(serial)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return None


def save_sim_flash(serial: str, flash: bytes) -> Path:
    """Write the flash of simulated board `serial` atomically (a crash never leaves half)."""
    path = sim_flash_path(serial)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".flash.partial")
    partial.write_bytes(bytes(flash))
    partial.replace(path)
    return path
