"""The channels of a run recording: topic, schema name and schema of each.

Every channel but one is JSON with a JSON schema. /arm/joint_state, thousands of messages a
run, is ROS 2 CDR with its ros2msg definition (arborist.recording.joint_state). Both are stored
in the file, so Foxglove, PlotJuggler and the `mcap` libraries read it without arborist. Log
times are robot time in nanoseconds (the sim's clock starts at 0). Units are in the field names
(rad, rad_s, nm, m, s).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from arborist.recording import joint_state

FORMAT = "arborist.run"
FORMAT_VERSION = 2
"""2: /arm/joint_state is CDR (it was JSON in 1; the reader reads both)."""

_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_POINTS = {"type": "array", "items": _VEC3}
_STATUS = {"type": "string", "enum": ["RUNNING", "SUCCESS", "FAILURE", "INVALID"]}


@dataclass(frozen=True)
class ChannelSpec:
    """One channel: its topic, schema name, what one message is and its fields.

    A JSON channel's schema is the JSON schema of `properties`; a CDR channel (`encoding`
    "cdr") carries the ros2msg `definition` instead, and `properties` only document its fields.
    """

    topic: str
    schema_name: str
    doc: str
    properties: dict[str, Any]
    required: tuple[str, ...]
    encoding: str = "json"
    definition: str = ""

    def schema(self) -> dict[str, Any]:
        """The channel's JSON schema (draft 2020-12)."""
        return {
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": self.schema_name,
            "description": self.doc,
            "type": "object",
            "properties": self.properties,
            "required": list(self.required),
        }

    def schema_bytes(self) -> bytes:
        return json.dumps(self.schema(), separators=(",", ":")).encode()

    def mcap_schema(self) -> tuple[str, bytes]:
        """(schema encoding, schema data) as the MCAP file stores them."""
        if self.encoding == "cdr":
            return "ros2msg", self.definition.encode()
        return "jsonschema", self.schema_bytes()


JOINT_STATE = ChannelSpec(
    "/arm/joint_state",
    joint_state.SCHEMA_NAME,
    "One state exchange with the arm: joint angles, velocities, load-cell torques, the setpoint "
    "in force (NaN before the first), gripper opening 0 (closed) .. 1 (open) and status flags.",
    {
        "t_s": {"type": "number"},
        "q_rad": _VEC3,
        "qd_rad_s": _VEC3,
        "torque_nm": _VEC3,
        "setpoint_rad": _VEC3,
        "gripper_opening": {"type": "number"},
        "flags": {"type": "integer"},
    },
    ("t_s", "q_rad", "qd_rad_s", "torque_nm", "setpoint_rad", "gripper_opening", "flags"),
    encoding="cdr",
    definition=joint_state.DEFINITION,
)
TREE_LAYOUT = ChannelSpec(
    "/tree/layout",
    "arborist.TreeLayout",
    "The behaviour tree in pre-order: `index` is what /tree/status refers to; parent -1 is the "
    "root. Sent when a tree starts (once per run).",
    {
        "nodes": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "index": {"type": "integer"},
                    "name": {"type": "string"},
                    "type": {"type": "string"},
                    "class": {"type": "string"},
                    "where": {"type": "string"},
                    "depth": {"type": "integer"},
                    "parent": {"type": "integer"},
                },
                "required": ["index", "name", "type", "class", "where", "depth", "parent"],
            },
        }
    },
    ("nodes",),
)
TREE_STATUS = ChannelSpec(
    "/tree/status",
    "arborist.TreeStatusChanges",
    "The nodes whose status changed in one tick (only ticks with changes are sent).",
    {
        "tick": {"type": "integer"},
        "t_s": {"type": "number"},
        "changes": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {"node": {"type": "integer"}, "status": _STATUS},
                "required": ["node", "status"],
            },
        },
    },
    ("tick", "t_s", "changes"),
)
TREE_OBJECT = ChannelSpec(
    "/tree/object",
    "arborist.CurrentObject",
    "The object a for_each loop is handling from now on (its `id`), or null when none.",
    {"t_s": {"type": "number"}, "object": {"type": ["string", "null"]}},
    ("t_s", "object"),
)
DETECTIONS = ChannelSpec(
    "/vision/detections",
    "arborist.Detections",
    "What vision found: positions in the robot base frame (m) and colours.",
    {
        "t_s": {"type": "number"},
        "detections": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {"position_m": _VEC3, "colour": {"type": "string"}},
                "required": ["position_m", "colour"],
            },
        },
    },
    ("t_s", "detections"),
)
TRACKS = ChannelSpec(
    "/vision/tracks",
    "arborist.Tracks",
    "The tracker's tracks after a camera frame (t_s: that frame's capture time, robot time): "
    "persistent id, colour, filtered position in the table plane (m, base frame) and velocity "
    "(m/s), frames since last seen.",
    {
        "t_s": {"type": "number"},
        "tracks": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "id": {"type": "integer"},
                    "colour": {"type": "string"},
                    "position_m": {"type": "array", "items": {"type": "number"}},
                    "velocity_m_s": {"type": "array", "items": {"type": "number"}},
                    "lost_frames": {"type": "integer"},
                },
                "required": ["id", "colour", "position_m", "velocity_m_s", "lost_frames"],
            },
        },
    },
    ("t_s", "tracks"),
)
PATH = ChannelSpec(
    "/motion/planned_path",
    "arborist.PlannedPath",
    "The tool path a motion skill planned (points in the base frame, m); empty clears it.",
    {"t_s": {"type": "number"}, "points_m": _POINTS},
    ("t_s", "points_m"),
)
OBJECT_EVENT = ChannelSpec(
    "/objects/events",
    "arborist.ObjectEvent",
    "A stage of an object's record (detected, measured, decided, done) or a failure, as the "
    "skills report it; `fields` are the report's fields of that call.",
    {
        "t_s": {"type": "number"},
        "object": {"type": "string"},
        "event": {"type": "string", "enum": ["detected", "measured", "decided", "done", "failed"]},
        "fields": {"type": "object"},
    },
    ("t_s", "object", "event", "fields"),
)
WORLD_OBJECTS = ChannelSpec(
    "/world/objects",
    "arborist.WorldObjects",
    "The simulated world's objects whose pose changed (all of them in the first message): base "
    "centre in m, and whether the gripper holds it.",
    {
        "t_s": {"type": "number"},
        "objects": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "id": {"type": "string"},
                    "colour": {},
                    "position_m": _VEC3,
                    "size_m": {"type": "number"},
                    "height_m": {"type": "number"},
                    "shape": {"type": "string"},
                    "held": {"type": "boolean"},
                },
                "required": ["id", "position_m", "held"],
            },
        },
    },
    ("t_s", "objects"),
)
WORLD_SCENE = ChannelSpec(
    "/world/scene",
    "arborist.WorldScene",
    "The table and bins of the simulated world (m), once at the start.",
    {"table": {"type": "object"}, "bins": {"type": "array", "items": {"type": "object"}}},
    ("table", "bins"),
)
CAMERA = ChannelSpec(
    "/vision/camera",
    "arborist.Camera",
    "The camera whose view is drawn: pose base <- camera (4x4, row-major) and intrinsics (px).",
    {
        "pose": {"type": "array"},
        "matrix": {"type": "array"},
        "width_px": {"type": "integer"},
        "height_px": {"type": "integer"},
    },
    ("pose", "matrix", "width_px", "height_px"),
)
INPUTS = ChannelSpec(
    "/run/inputs",
    "arborist.RunInputs",
    "What the run was given: mission, robot, world and camera files (absolute paths with the "
    "SHA-256 of their contents), device, seed and the recording format.",
    {
        "format": {"type": "string"},
        "version": {"type": "integer"},
        "mission": {"type": "string"},
        "device": {"type": "string"},
        "seed": {"type": "integer"},
        "rate_hz": {"type": "number"},
        "files": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "properties": {"path": {"type": "string"}, "sha256": {"type": ["string", "null"]}},
            },
        },
    },
    ("format", "version", "mission", "device", "seed", "files"),
)
REPORT = ChannelSpec(
    "/run/report",
    "arborist.RunReport",
    "The run report at the end (the same document as <run>.json).",
    {"outcome": {"type": "string"}, "reason": {"type": "string"}},
    ("outcome", "reason"),
)

CHANNELS: tuple[ChannelSpec, ...] = (
    INPUTS,
    JOINT_STATE,
    TREE_LAYOUT,
    TREE_STATUS,
    TREE_OBJECT,
    DETECTIONS,
    TRACKS,
    CAMERA,
    PATH,
    OBJECT_EVENT,
    WORLD_SCENE,
    WORLD_OBJECTS,
    REPORT,
)
BY_TOPIC = {spec.topic: spec for spec in CHANNELS}
