"""The installed `arborist.plugins` entry points, remembered between runs.

Finding them means importing importlib.metadata (and the e-mail parser it reads metadata with)
and reading the entry_points.txt of every installed distribution: about 15 ms of every start-up
with 160 packages installed, 6 % of `arborist validate`. So the list found is kept in the user's
cache folder under a key made of the interpreter, `sys.path` and the modification time of each
of its folders (installing, upgrading or removing a package there adds or removes a
`*.dist-info` folder, which changes its folder's time), as stevedore does for OpenStack. The
file keeps the lists of the last few keys (`KEPT_KEYS`): `arborist` and `python -m arborist`
see different `sys.path`s, and so do a virtual environment and the interpreter it was made from.
On any doubt (no cache yet, an unknown key, an unreadable or foreign file) the distributions are
read again and the cache rewritten; a cache that cannot be written is not an error.
`ARBORIST_PLUGIN_CACHE=off` turns it off (the distributions are read on every start).
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import sys
from pathlib import Path
from typing import Any

from arborist.yamlsource import read_source

CACHE_ENV = "ARBORIST_PLUGIN_CACHE"
FORMAT = 2
KEPT_KEYS = 8
"""The most keys (interpreter and sys.path) whose lists the cache file keeps, newest first."""
MAX_CACHE_BYTES = 1 << 20
"""A cache file larger than this (bytes) is not ours: the distributions are read instead."""


def cache_folder() -> Path:
    """$XDG_CACHE_HOME/arborist, else ~/.cache/arborist."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "arborist"


def installed_key() -> str:
    """What decides which distributions are installed, as text: the interpreter, sys.path and
    each of its entries' modification time (ns; -1 where it cannot be read)."""
    parts: list[Any] = [FORMAT, sys.executable, sys.prefix, sys.version]
    for entry in sys.path:
        try:
            parts.append([entry, os.stat(entry or ".").st_mtime_ns])
        except (OSError, ValueError):
            parts.append([entry, -1])
    return json.dumps(parts, ensure_ascii=True)


def scan(group: str) -> list[tuple[str, str]]:
    """(name, value) of the group's entry points, as importlib.metadata finds them now."""
    import importlib.metadata

    return [(ep.name, ep.value) for ep in importlib.metadata.entry_points(group=group)]


def entry_points(group: str) -> list[tuple[str, str]]:
    """(name, value) of the group's installed entry points: from the cache when it holds
    today's key, else read from the distributions (and added to the cache, newest first)."""
    if os.environ.get(CACHE_ENV, "").strip().lower() in ("off", "0", "no", "false"):
        return scan(group)
    key = installed_key()
    path = cache_folder() / f"entry-points-{group}.json"
    kept = _read(path)
    for entry in kept:
        if entry["key"] == key:
            return [(name, value) for name, value in entry["entry_points"]]
    found = scan(group)
    newest = {"key": key, "entry_points": found}
    _write(path, {"format": FORMAT, "lists": [newest, *kept[: KEPT_KEYS - 1]]})
    return found


def _read(path: Path) -> list[dict[str, Any]]:
    """The cache file's lists that are well formed ({"key": text, "entry_points": [[name,
    value], ...]}); none if the file is missing, unreadable, of another format or not ours."""
    try:
        # read_source: a FIFO or device there is refused, not waited on; the size is capped
        data = json.loads(read_source(path, max_bytes=MAX_CACHE_BYTES))
        if data.get("format") != FORMAT or not isinstance(data.get("lists"), list):
            return []
        return [entry for entry in data["lists"][:KEPT_KEYS] if _well_formed(entry)]
    except (OSError, ValueError, TypeError, AttributeError):
        return []  # no cache yet, or not one of ours: the distributions are read


def _well_formed(entry: Any) -> bool:
    if not isinstance(entry, dict) or not isinstance(entry.get("key"), str):
        return False
    found = entry.get("entry_points")
    return isinstance(found, list) and all(
        isinstance(pair, list) and len(pair) == 2 and all(isinstance(s, str) for s in pair)
        for pair in found
    )


def _write(path: Path, data: dict[str, Any]) -> None:
    """Write the cache file whole (a temporary file renamed), or not at all."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary.write_text(json.dumps(data), encoding="utf-8")
        os.replace(temporary, path)
    except OSError:
        try:
            temporary.unlink(missing_ok=True)
        except OSError:
            pass


def load(value: str) -> Any:
    """The object an entry point's value names: 'package.module' or 'package.module:attr.sub'
    (an '[extras]' part is ignored, as importlib.metadata's EntryPoint.load does)."""
    target = value.split("[", 1)[0].strip()
    module_name, _, attributes = target.partition(":")
    module = importlib.import_module(module_name.strip())
    names = [name for name in attributes.strip().split(".") if name]
    return functools.reduce(getattr, names, module)
