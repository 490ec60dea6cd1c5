"""Shared pytest configuration for the arborist test suite."""

import os
import tempfile

import pytest
from hypothesis import settings

# The simulated boards keep their flash (calibration) in the state folder: never the user's own.
# Set here for what runs at collection; each test then gets a fresh one (below).
os.environ["ARBORIST_STATE_DIR"] = tempfile.mkdtemp(prefix="arborist-test-state-")


@pytest.fixture(autouse=True)
def fresh_machine_state(monkeypatch: pytest.MonkeyPatch, tmp_path_factory: pytest.TempPathFactory):
    """Every test starts with simulated arms that were never calibrated, as on a fresh machine
    (and its subprocesses inherit that): a test cannot pass only because an earlier one homed
    the simulated arm and left its flash behind."""
    monkeypatch.setenv("ARBORIST_STATE_DIR", str(tmp_path_factory.mktemp("arborist-state")))


# CI is a gate: the same examples every run (derandomized), so a submission cannot fail on a
# counterexample drawn by chance. Developers' runs stay random and keep finding new ones.
settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
