"""Shared pytest configuration for the arborist test suite."""

import os
import tempfile

from hypothesis import settings

# The simulated boards keep their flash (calibration) in the state folder: never the user's own.
# Tests that need a fresh, uncalibrated simulated arm point ARBORIST_STATE_DIR at their tmp_path.
os.environ["ARBORIST_STATE_DIR"] = tempfile.mkdtemp(prefix="arborist-test-state-")

# CI is a gate: the same examples every run (derandomized), so a submission cannot fail on a
# counterexample drawn by chance. Developers' runs stay random and keep finding new ones.
settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
