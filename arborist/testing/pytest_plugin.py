"""The `arborist` pytest plugin (entry point group `pytest11`): fixtures for mission tests.

    def test_sorts(arborist_mission):
        h = arborist_mission("missions/sort.yaml", device="mock", seed=1)
        h.run_until_done(timeout_s=60)
        h.assert_outcome("success")

Harnesses made by the fixture are closed after the test (an unfinished run is stopped safely),
write their JSON run report under the test's tmp_path, and when the test fails, the state of
each run (outcome, the last node statuses, the last report entries) is added to pytest's
failure report as an "arborist" section. The plugin imports the engine only when a test asks
for the fixture, so it costs nothing in other test suites.

Under pytest, `arborist run` opens no live meshcat view (the plugin sets ARBORIST_NO_VIEW=1,
which subprocesses inherit, unless it is already set): a test suite starts no view server and
no browser port, as if every run had --no-view. Set ARBORIST_NO_VIEW=0 to have one.

The simulated arms of a test session keep their flash (their calibration) in a folder of the
session's own under pytest's temporary directory (ARBORIST_STATE_DIR, inherited by
subprocesses, unless it is already set): a suite starts with never-calibrated simulated arms
on every machine, so it passes or fails the same on a laptop where `arborist calibrate arm` was
run and on a fresh CI machine, and it leaves the user's own simulated arms as they were.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from arborist.testing.harness import MissionHarness

HARNESSES = pytest.StashKey[list]()
NO_VIEW_ENV = "ARBORIST_NO_VIEW"
STATE_ENV = "ARBORIST_STATE_DIR"  # arborist.drivers.state.STATE_ENV, not imported: see the doc


def pytest_configure(config: pytest.Config) -> None:
    """Turn the CLI's live view off for the test session (see the module doc)."""
    os.environ.setdefault(NO_VIEW_ENV, "1")


@pytest.fixture(scope="session", autouse=True)
def arborist_machine_state(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """The session's simulated arms keep their flash in a session folder (see the module doc)."""
    if os.environ.get(STATE_ENV):
        yield  # the user chose the folder
        return
    os.environ[STATE_ENV] = str(tmp_path_factory.mktemp("arborist-state"))
    try:
        yield
    finally:
        os.environ.pop(STATE_ENV, None)


@pytest.fixture
def arborist_mission(
    request: pytest.FixtureRequest, tmp_path: Path
) -> Iterator[Callable[..., MissionHarness]]:
    """A factory: `arborist_mission(path, device="mock", world=None, seed=0, **options)` returns
    a MissionHarness (options as for MissionHarness: registry, robot, device_options, ...)."""
    from arborist.testing.harness import MissionHarness

    made: list[MissionHarness] = []
    request.node.stash[HARNESSES] = made

    def make(
        mission: str | Path,
        *,
        device: str = "mock",
        world: str | Path | None = None,
        seed: int = 0,
        **options: Any,
    ) -> MissionHarness:
        stem = Path(mission).stem
        options.setdefault("report_path", tmp_path / f"{stem}-{seed}-{len(made) + 1}.json")
        harness = MissionHarness(mission, device=device, world=world, seed=seed, **options)
        made.append(harness)
        return harness

    yield make
    for harness in made:
        harness.close()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[Any]:
    """Add each harness's run state to the report of a failed test."""
    report = yield
    if report.when == "call" and report.failed:
        for index, harness in enumerate(item.stash.get(HARNESSES, []), start=1):
            report.sections.append((f"arborist mission {index}", harness.describe()))
    return report
