"""Helpers shared by the mission tests (no tests here).

`declared_entry_points()` reads the `arborist.plugins` entry points from pyproject.toml, so the
tests exercise exactly what an install advertises even before the editable install is refreshed.
"""

from __future__ import annotations

import importlib.metadata
import textwrap
import tomllib
from pathlib import Path

from arborist.mission import Registry, builtin_registry

ROOT = Path(__file__).resolve().parents[1]


def declared_entry_points() -> list[importlib.metadata.EntryPoint]:
    """The arborist.plugins entry points pyproject.toml declares."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = project.get("entry-points", {}).get("arborist.plugins", {})
    return [
        importlib.metadata.EntryPoint(name=name, value=value, group="arborist.plugins")
        for name, value in declared.items()
    ]


def generic_registry() -> Registry:
    """Built-ins plus the plugins declared in pyproject.toml (the generic behaviours)."""
    registry = builtin_registry()
    for entry_point in declared_entry_points():
        registry.register(entry_point.load(), entry_point.name)
    assert not registry.problems
    return registry


def write(folder: Path, name: str, text: str) -> Path:
    """Write a dedented file under folder and return its path."""
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def patch_entry_points(monkeypatch, extra: list[importlib.metadata.EntryPoint] = ()) -> None:
    """Make importlib.metadata.entry_points(group=arborist.plugins) return the declared ones."""
    real = importlib.metadata.entry_points

    def entry_points(**kwargs):
        if kwargs.get("group") == "arborist.plugins":
            return importlib.metadata.EntryPoints([*declared_entry_points(), *extra])
        return real(**kwargs)

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    monkeypatch.setenv("ARBORIST_PLUGIN_CACHE", "off")  # read them, not last start's list
    from arborist.mission import registry

    monkeypatch.setattr(registry, "_DEFAULT", None)
