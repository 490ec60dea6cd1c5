"""arborist.testing: tree-level tests of missions and plugins on the mock or sim device.

    from arborist.testing import MissionHarness
    from py_trees.common import Status

    def test_a_lost_device_stops_the_sort():
        with MissionHarness("missions/sort.yaml", device="mock", seed=1) as h:
            h.device_faults.lose_device(at_s=2.0)
            h.run_until_done(timeout_s=30)
            h.assert_outcome("error", reason_contains="DeviceDisconnected")

Under pytest (the `arborist` plugin is registered through the `pytest11` entry point) the
fixture `arborist_mission` makes harnesses that are closed after the test, write their run
report under the test's tmp_path and add the run's state to the failure report. See
docs/testing-missions.md.

Modules: harness (MissionHarness: build, tick, script, read), assertions (assert_* and failure
messages), recording (per-tick node visits), patterns (status patterns with `...`), faults
(device faults on mock and sim), world_script (objects, weights, world faults), campaigns
(`campaign(...)`: a mission over many seeds and faults, with assertions on the success rate
and the reasons; docs/campaigns.md), node_context (`node_context(robot)`: a Context for testing
one node without a mission), pytest_plugin.
Names are imported on first use, so loading the pytest plugin costs nothing until a test
asks for a harness.
"""

from __future__ import annotations

from arborist.lazy import lazy_exports

_EXPORTS = {
    "CampaignCheck": "arborist.testing.campaigns",
    "DeviceFaults": "arborist.testing.faults",
    "UnsupportedFaultError": "arborist.testing.faults",
    "FaultyTransport": "arborist.testing.faults",
    "HarnessError": "arborist.testing.harness",
    "MissionAssertionError": "arborist.testing.assertions",
    "MissionHarness": "arborist.testing.harness",
    "Visit": "arborist.testing.recording",
    "WorldScript": "arborist.testing.world_script",
    "as_status": "arborist.testing.patterns",
    "campaign": "arborist.testing.campaigns",
    "collapse": "arborist.testing.patterns",
    "matches": "arborist.testing.patterns",
    "node_context": "arborist.testing.node_context",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
