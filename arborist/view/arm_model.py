"""The arm as the live view draws it: DH frames, link solids sized from the DH table, CAD meshes.

Each link i (1-based) is drawn in DH frame i, the frame at the link's far end that moves with
joint i: a box along x_i for the DH `a` length, a cylinder along z_(i-1) for the `d` offset and a
hub on the next joint's axis. A joint entry of the robot description may name a CAD mesh that
replaces the solids of its link:

    joints:
      - name: shoulder
        ...
        mesh: meshes/shoulder.stl          # or a mapping:
        mesh: {file: meshes/shoulder.stl, scale: 0.001, origin_m: [0, 0, 0], rpy_deg: [0, 0, 0],
               colour: [0.8, 0.4, 0.1]}

The mesh is expressed in the link's DH frame (the frame `link_com_m` uses), `scale` converts the
file's unit to metres (0.001 for millimetre CAD), the path is relative to the description file.
STL, OBJ and DAE files are accepted. `arborist.robot` ignores the field; this module reads it from
the raw YAML so that a bad mesh entry is reported with its file:line:col.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from arborist.robot import RobotDescription
from arborist.yamlsource import (
    Locations,
    YamlSyntaxError,
    format_path,
    load_yaml,
    number_text_hint,
)

MESH_FORMATS = {".stl": "stl", ".obj": "obj", ".dae": "dae"}
_MESH_KEYS = {"file", "scale", "origin_m", "rpy_deg", "colour"}


class ArmModelError(ValueError):
    """A mesh entry of a robot description is malformed; names file:line:col and the field."""


@dataclass(frozen=True)
class LinkMesh:
    """A CAD mesh for one link, placed in that link's DH frame."""

    joint_index: int
    path: Path
    format: str
    scale: float
    offset: np.ndarray  # (4, 4) link frame -> mesh frame, without the scale
    colour: tuple[float, float, float] | None


@dataclass(frozen=True)
class Piece:
    """One solid of the arm model: a primitive or a mesh attached to a DH frame.

    `kind` is "box" (size_m = x, y, z edge lengths), "cylinder" (size_m = length, radius; axis
    along the offset's y, as three.js draws cylinders) or "mesh". `offset` places it in frame
    `frame` (0 = base, i = DH frame i).
    """

    name: str
    frame: int
    kind: str
    size_m: tuple[float, ...]
    offset: np.ndarray
    colour: int
    mesh: LinkMesh | None = None


def dh_frames(description: RobotDescription, q_rad: Any) -> np.ndarray:
    """World poses of DH frames 0..n for joint angles q (rad), shape (..., n + 1, 4, 4).

    Standard DH: T_i = Rz(q_i + theta_offset) Tz(d) Tx(a) Rx(alpha); frame 0 is the base frame
    (the world frame of the cell), frame n is the tool.
    """
    q = np.asarray(q_rad, dtype=float)
    n = len(description.joints)
    if q.shape[-1:] != (n,):
        raise ValueError(f"q must have {n} joint angles (rad) in its last axis, got {q.shape}")
    lead = q.shape[:-1]
    frames = np.empty((*lead, n + 1, 4, 4))
    frames[..., 0, :, :] = np.eye(4)
    for i, joint in enumerate(description.joints):
        theta = q[..., i] + joint.theta_offset_rad
        ct, st = np.cos(theta), np.sin(theta)
        ca, sa = math.cos(joint.alpha_rad), math.sin(joint.alpha_rad)
        local = np.zeros((*lead, 4, 4))
        local[..., 0, 0] = ct
        local[..., 0, 1] = -st * ca
        local[..., 0, 2] = st * sa
        local[..., 0, 3] = joint.a_m * ct
        local[..., 1, 0] = st
        local[..., 1, 1] = ct * ca
        local[..., 1, 2] = -ct * sa
        local[..., 1, 3] = joint.a_m * st
        local[..., 2, 1] = sa
        local[..., 2, 2] = ca
        local[..., 2, 3] = joint.d_m
        local[..., 3, 3] = 1.0
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ local
    return frames


def translation(p: Any) -> np.ndarray:
    """A 4x4 transform translating by p (m)."""
    t = np.eye(4)
    t[:3, 3] = np.asarray(p, dtype=float)
    return t


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """A 4x4 rotation Rz(yaw) Ry(pitch) Rx(roll), angles in rad."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    r = np.eye(4)
    r[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    return r


def segment_transform(start: Any, end: Any) -> np.ndarray:
    """Pose placing a y-axis primitive (a three.js cylinder or box) centred between two points."""
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    axis = b - a
    length = float(np.linalg.norm(axis))
    pose = translation((a + b) / 2.0)
    if length < 1e-12:
        return pose
    u = axis / length
    y = np.array([0.0, 1.0, 0.0])
    if float(np.dot(y, u)) >= 0.0:
        pose[:3, :3] = _rotation_between(y, u)
    else:  # near -y the formula divides by ~0: flip y onto -y first, then turn -y onto u
        pose[:3, :3] = _rotation_between(-y, u) @ np.diag([1.0, -1.0, -1.0])
    return pose


def _rotation_between(s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector s onto unit vector u, for s·u >= 0 (Rodrigues)."""
    v = np.cross(s, u)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + float(np.dot(s, u)))


def link_thickness_m(description: RobotDescription) -> float:
    """Cross-section of the link solids: a fraction of the longest DH length, 2..5 cm."""
    longest = max(max(abs(j.a_m), abs(j.d_m)) for j in description.joints)
    return min(0.05, max(0.02, 0.18 * longest))


def arm_pieces(
    description: RobotDescription, meshes: dict[int, LinkMesh] | None = None
) -> list[Piece]:
    """The solids of the arm: base plate, column, links and hubs (or CAD meshes where given)."""
    from arborist.view import colours

    meshes = meshes or {}
    w = link_thickness_m(description)
    n = len(description.joints)
    pieces = [
        Piece(
            "base_plate",
            0,
            "cylinder",
            (0.4 * w, 2.2 * w),
            translation((0.0, 0.0, 0.2 * w)) @ _y_to_z(),
            colours.ARM_JOINT,
        )
    ]
    first = description.joints[0]
    if abs(first.a_m) < 1e-9:
        pieces.append(
            Piece("hub_0", 0, "cylinder", (1.2 * w, 0.75 * w), _y_to_z(), colours.ARM_JOINT)
        )
    for i, joint in enumerate(description.joints, start=1):
        if i - 1 in meshes:
            mesh = meshes[i - 1]
            pieces.append(
                Piece(
                    f"link_{i}_mesh",
                    i,
                    "mesh",
                    (mesh.scale,),
                    mesh.offset @ np.diag([mesh.scale, mesh.scale, mesh.scale, 1.0]),
                    colours.to_hex(mesh.colour) if mesh.colour else colours.ARM,
                    mesh,
                )
            )
            continue
        sa, ca = math.sin(joint.alpha_rad), math.cos(joint.alpha_rad)
        elbow = np.array([-joint.a_m, 0.0, 0.0])
        if abs(joint.d_m) > 1e-9:
            start = elbow - joint.d_m * np.array([0.0, sa, ca])
            pieces.append(
                Piece(
                    f"link_{i}_d",
                    i,
                    "cylinder",
                    (abs(joint.d_m), 0.55 * w),
                    segment_transform(start, elbow),
                    colours.ARM,
                )
            )
        if abs(joint.a_m) > 1e-9:
            pieces.append(
                Piece(
                    f"link_{i}_a",
                    i,
                    "box",
                    (abs(joint.a_m), w, 0.8 * w),
                    translation(elbow / 2.0),
                    colours.ARM,
                )
            )
        if i < n:
            pieces.append(
                Piece(f"hub_{i}", i, "cylinder", (1.3 * w, 0.7 * w), _y_to_z(), colours.ARM_JOINT)
            )
    return pieces


def gripper_pieces(
    description: RobotDescription, opening: float
) -> list[tuple[str, tuple[float, float, float], np.ndarray]]:
    """The gripper's palm and two fingers in the tool frame for an opening 0 (closed)..1 (open).

    Returns (name, box size (m), pose in tool frame). The jaws close along the tool frame's z
    (the pitch joints' axis) and reach along x, past the tool point.
    """
    w = link_thickness_m(description)
    gap = float(np.clip(opening, 0.0, 1.0)) * description.gripper.max_opening_m
    finger = (0.9 * w, 0.5 * w, 0.2 * w)
    half = gap / 2.0 + finger[2] / 2.0
    palm_z = description.gripper.max_opening_m + 2 * finger[2]
    return [
        ("palm", (0.25 * w, 0.6 * w, palm_z), translation((-0.45 * w, 0.0, 0.0))),
        ("finger_a", finger, translation((0.1 * w, 0.0, half))),
        ("finger_b", finger, translation((0.1 * w, 0.0, -half))),
    ]


def _y_to_z() -> np.ndarray:
    """Rotation turning three.js' y-axis cylinders to stand along z."""
    r = np.eye(4)
    r[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    return r


def load_link_meshes(description: RobotDescription) -> dict[int, LinkMesh]:
    """The CAD meshes named by the description's joints (`mesh:`), by joint index.

    Reads the description's source file again (the `RobotDescription` does not carry the field);
    a description without a readable source file has no meshes.
    """
    source = Path(description.source)
    if not source.is_file():
        return {}
    try:
        data, locations = load_yaml(source)
    except YamlSyntaxError as error:
        raise ArmModelError(str(error)) from None
    return parse_link_meshes(data, locations, source.parent)


def parse_link_meshes(data: Any, locations: Locations, folder: Path) -> dict[int, LinkMesh]:
    """Validate the `mesh` entries of already-parsed description data; paths relative to folder."""
    joints = data.get("joints") if isinstance(data, dict) else None
    if not isinstance(joints, list):
        return {}
    meshes: dict[int, LinkMesh] = {}
    for index, joint in enumerate(joints):
        if isinstance(joint, dict) and "mesh" in joint:
            meshes[index] = _parse_mesh(
                joint["mesh"], ("joints", index, "mesh"), index, locations, folder
            )
    return meshes


def _fail(locations: Locations, path: tuple, message: str) -> ArmModelError:
    return ArmModelError(f"{locations.of(path)}: {format_path(path)}: {message}")


def _parse_mesh(
    entry: Any, path: tuple, index: int, locations: Locations, folder: Path
) -> LinkMesh:
    if isinstance(entry, str):
        entry = {"file": entry}
    if not isinstance(entry, dict):
        raise _fail(locations, path, "expected a file path or a mapping with 'file'")
    for key in entry:
        if key not in _MESH_KEYS:
            raise _fail(
                locations,
                (*path, key),
                f"unknown field; expected one of {', '.join(sorted(_MESH_KEYS))}",
            )
    file = entry.get("file")
    if not isinstance(file, str) or not file.strip():
        raise _fail(locations, (*path, "file"), f"expected a mesh file path, got {file!r}")
    mesh_path = Path(file)
    if not mesh_path.is_absolute():
        mesh_path = folder / mesh_path
    fmt = MESH_FORMATS.get(mesh_path.suffix.lower())
    if fmt is None:
        raise _fail(
            locations,
            (*path, "file"),
            f"unsupported mesh format '{mesh_path.suffix}'; use one of {', '.join(MESH_FORMATS)}",
        )
    if not mesh_path.is_file():
        raise _fail(locations, (*path, "file"), f"mesh file not found: {mesh_path}")
    scale = _number(entry.get("scale", 1.0), locations, (*path, "scale"))
    if scale <= 0:
        raise _fail(locations, (*path, "scale"), f"must be > 0, got {scale}")
    origin = _vector(entry.get("origin_m", [0.0, 0.0, 0.0]), locations, (*path, "origin_m"))
    rpy = _vector(entry.get("rpy_deg", [0.0, 0.0, 0.0]), locations, (*path, "rpy_deg"))
    colour = None
    if "colour" in entry:
        rgb = _vector(entry["colour"], locations, (*path, "colour"))
        if not all(0.0 <= c <= 1.0 for c in rgb):
            raise _fail(locations, (*path, "colour"), f"components must be in 0..1, got {rgb}")
        colour = (rgb[0], rgb[1], rgb[2])
    offset = translation(origin) @ rpy_matrix(*(math.radians(a) for a in rpy))
    return LinkMesh(index, mesh_path, fmt, scale, offset, colour)


def _number(value: Any, locations: Locations, path: tuple) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        hint = number_text_hint(value)
        raise _fail(locations, path, f"expected a finite number, got {value!r}{hint}")
    return float(value)


def _vector(value: Any, locations: Locations, path: tuple) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise _fail(locations, path, f"expected a list of 3 numbers, got {value!r}")
    x, y, z = (_number(v, locations, (*path, i)) for i, v in enumerate(value))
    return (x, y, z)
