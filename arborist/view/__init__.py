"""arborist.view: the live view of a run in meshcat (arm, world, tree) and its replay.

    view = LiveView(description)        # or: with LiveView() as view:
    print("live view:", view.start())   # starts meshcat's server; prints nothing else
    observers.append(view)              # a mission tick observer (arm pose + node statuses)
    view.publish_world(world); view.publish_camera(camera); view.publish_trajectory(points)
    view.close()

Publishing never blocks: the newest value of each kind goes to the feeder process, which owns
the scene and sends meshcat only what changed, at most `rate_hz` frames a second.
`arborist replay` plays a run's recording (arborist.recording; `TreeRecorder` is its recorder's
older name) back into this view.
"""

from arborist.view.arm_model import ArmModelError, LinkMesh, dh_frames, load_link_meshes
from arborist.view.backend import MeshcatSink, ViewError
from arborist.view.publisher import DEFAULT_RATE_HZ, LiveView, ViewStats
from arborist.view.recorder import RunFiles, TreeRecorder, run_files
from arborist.view.replay import PlayStats, Recording, ReplayError, load_recording, play
from arborist.view.scene import Scene
from arborist.view.session import live_view_of, run_observers
from arborist.view.tree_panel import TreeLayout, TreeRow, normalise_status
from arborist.view.world_state import (
    BinState,
    CameraState,
    Detection,
    ObjectState,
    TableState,
)

__all__ = [
    "DEFAULT_RATE_HZ",
    "ArmModelError",
    "BinState",
    "CameraState",
    "Detection",
    "LinkMesh",
    "LiveView",
    "MeshcatSink",
    "ObjectState",
    "PlayStats",
    "Recording",
    "ReplayError",
    "RunFiles",
    "Scene",
    "TableState",
    "TreeLayout",
    "TreeRecorder",
    "TreeRow",
    "ViewError",
    "ViewStats",
    "dh_frames",
    "live_view_of",
    "load_link_meshes",
    "load_recording",
    "normalise_status",
    "play",
    "run_files",
    "run_observers",
]
