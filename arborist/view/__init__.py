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

Names are imported on first use (PEP 562 `__getattr__`): only the process that draws (the
feeder, or a test's local scene) imports meshcat, which brings IPython with it (~0.4 s); a run,
with a live view or without, and the recorder's use of the world records do not.
"""

from __future__ import annotations

from arborist.lazy import lazy_exports

_SOURCES = {
    "arborist.view.arm_model": ("ArmModelError", "LinkMesh", "dh_frames", "load_link_meshes"),
    "arborist.view.backend": ("MeshcatSink", "ViewError"),
    "arborist.view.publisher": ("DEFAULT_RATE_HZ", "LiveView", "ViewStats"),
    "arborist.view.recorder": ("RunFiles", "TreeRecorder", "run_files"),
    "arborist.view.replay": ("PlayStats", "Recording", "ReplayError", "load_recording", "play"),
    "arborist.view.scene": ("Scene",),
    "arborist.view.session": ("live_view_of", "run_observers"),
    "arborist.view.tree_panel": ("TreeLayout", "TreeRow", "normalise_status"),
    "arborist.view.world_state": (
        "BinState",
        "CameraState",
        "Detection",
        "ObjectState",
        "TableState",
    ),
}
_MODULE_OF = {name: module for module, names in _SOURCES.items() for name in names}

__all__ = sorted(_MODULE_OF)

__getattr__, __dir__ = lazy_exports(__name__, _MODULE_OF, globals())
