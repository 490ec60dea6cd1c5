"""Packaging: a fresh clone's install reads pyproject.toml without a setuptools warning."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _warnings_applying(project: Path) -> list[str]:
    """Every warning setuptools gives while applying `project`'s pyproject.toml, as the install's
    build backend does (the build-system's setuptools, >= 77 as pyproject.toml requires)."""
    from setuptools.config.pyprojecttoml import apply_configuration
    from setuptools.dist import Distribution

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        apply_configuration(Distribution(), project / "pyproject.toml")
    return [f"{w.category.__name__}: {str(w.message).splitlines()[0]}" for w in caught]


def test_the_install_reads_pyproject_without_a_deprecation_warning(tmp_path):
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, tmp_path / name)
    assert _warnings_applying(tmp_path) == []


def test_the_check_sees_the_old_license_table(tmp_path):
    """The check can fail: the deprecated `license = {text = ...}` form is reported."""
    text = (ROOT / "pyproject.toml").read_text()
    if text.count('license = "MIT"') != 1:
        pytest.fail("pyproject.toml's license is no longer the SPDX string 'MIT'")
    (tmp_path / "pyproject.toml").write_text(
        text.replace('license = "MIT"', 'license = {text = "MIT"}')
    )
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    assert any("license" in w and "Deprecation" in w for w in _warnings_applying(tmp_path))
