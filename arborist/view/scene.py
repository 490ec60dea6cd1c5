"""The live scene: turns arm, world and tree state into meshcat commands, sending only changes.

`Scene` owns the meshcat scene tree under /meshcat/arborist and remembers what it last sent: each
`update_*` call compares the new state with that and emits only the commands that change the
picture (a moved frame, a recoloured node, a moved object). It talks to a `Sink` (the meshcat
connection, or a recorder in tests) and is used by one thread only, the publisher's.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import meshcat.geometry as g
import numpy as np

from arborist.robot import RobotDescription
from arborist.view import colours
from arborist.view.arm_model import (
    LinkMesh,
    Piece,
    arm_pieces,
    dh_frames,
    gripper_pieces,
    translation,
)
from arborist.view.meshcat_server import READY_PATH
from arborist.view.tree_panel import TreeLayout, render_label, resolve_statuses
from arborist.view.world_state import (
    STATE_KINDS,
    BinState,
    CameraState,
    Detection,
    ObjectState,
    TableState,
    frustum_segments,
)

ROOT = "/meshcat/arborist"
#: the browser's camera; what hangs under it stays fixed on the screen (meshcat's orbit controls
#: move this object)
CAMERA_OBJECT = "/Cameras/default/rotated/<object>"
#: the tree panel: a screen-fixed overlay under the camera, drawn over the scene
PANEL = f"{CAMERA_OBJECT}/arborist_tree"
#: the orbit target: right of the cell's centre, so the cell sits left of the panel on screen
CAMERA_TARGET_M = (0.16, 0.069, 0.08)
CAMERA_POSITION_M = (0.474, -0.113, 0.292)
FOV_DEG = 75.0  # meshcat's camera (vertical field of view)
#: the panel plane's distance in front of the camera, in camera units (only its ratio to the
#: sizes below matters: the panel is drawn over everything, at any distance)
PANEL_DEPTH = 1.0
_HALF_H = PANEL_DEPTH * float(np.tan(np.radians(FOV_DEG / 2)))
#: the panel's size and its top-left corner, as fractions of the half screen height (so it keeps
#: its place and size on the screen for any window of width/height >= 1.45)
PANEL_HEIGHT = 1.84 * _HALF_H
PANEL_WIDTH = 0.80 * _HALF_H
PANEL_LEFT = 0.64 * _HALF_H
PANEL_TOP = 0.94 * _HALF_H
#: drawn after everything (in three.js' transparent pass, highest order), ignoring depth
PANEL_ORDER = 1000
_TOL = 1e-7


class Sink(Protocol):
    """Where scene commands go: a meshcat connection, or a recorder in tests."""

    def set_object(self, path: str, obj: Any) -> None: ...
    def set_transform(self, path: str, matrix: np.ndarray) -> None: ...
    def set_property(self, path: str, key: str, value: Any) -> None: ...
    def delete(self, path: str) -> None: ...


def _rgba(rgb: tuple[float, float, float]) -> list[float]:
    return [float(rgb[0]), float(rgb[1]), float(rgb[2]), 1.0]


def _key(name: str) -> str:
    """A scene-path segment from any text (meshcat paths split on '/')."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in str(name)) or "_"


class Scene:
    """The cell's meshcat scene: static parts once, then diffs of the moving parts."""

    def __init__(
        self,
        sink: Sink,
        description: RobotDescription,
        meshes: Mapping[int, LinkMesh] | None = None,
    ):
        self.sink = sink
        self.description = description
        self.meshes = dict(meshes or {})
        #: the jaws hang under the tool frame, so they move with it at no extra command
        self.gripper_path = f"{ROOT}/arm/frame_{len(description.joints)}/gripper"
        self.messages = 0
        self._frames: np.ndarray | None = None
        self._q: np.ndarray | None = None
        self._opening: float | None = None
        self._layout: TreeLayout | None = None
        self._row_paths: dict[str, str] = {}
        self._statuses: dict[str, str] = {}
        self._objects: dict[str, ObjectState] = {}
        self._object_poses: dict[str, np.ndarray] = {}
        self._bins: dict[str, BinState] = {}
        self._table: TableState | None = None
        self._detections: list[Detection] = []
        self._markers = 0
        self._trajectory: np.ndarray | None = None
        self._camera: CameraState | None = None

    # ---- commands, counted -------------------------------------------------------------
    def _set_object(self, path: str, obj: Any) -> None:
        self.sink.set_object(path, obj)
        self.messages += 1

    def _set_transform(self, path: str, matrix: np.ndarray) -> None:
        self.sink.set_transform(path, matrix)
        self.messages += 1

    def _set_property(self, path: str, key: str, value: Any) -> None:
        self.sink.set_property(path, key, value)
        self.messages += 1

    def _delete(self, path: str) -> None:
        self.sink.delete(path)
        self.messages += 1

    # ---- static parts -------------------------------------------------------------------
    def build(self, q_rad: Any | None = None, table: TableState | None = None) -> None:
        """Clear the scene and draw the camera view, table, arm (at q, default home) and gripper."""
        # The camera and the hidden grid first: the server replays its scene tree to a new
        # browser in the order paths were first set, so these come before the meshes.
        self._set_transform("/Cameras/default", np.eye(4))
        self._set_property("/Grid", "visible", False)
        self._set_property("/Axes", "visible", False)
        self._delete(ROOT)
        self._delete(PANEL)
        self._layout = None
        self.set_view(CAMERA_POSITION_M, CAMERA_TARGET_M)
        self.update_table(table or TableState())
        for piece in arm_pieces(self.description, self.meshes):
            self._draw_piece(piece)
        for name, size, _pose in gripper_pieces(self.description, 1.0):
            self._set_object(
                f"{self.gripper_path}/{name}",
                g.Mesh(g.Box(list(size)), g.MeshLambertMaterial(color=colours.GRIPPER)),
            )
        self._frames = None
        self._opening = None
        q = self.description.home_rad if q_rad is None else q_rad
        self.update_arm(q, 1.0)
        # the last path a new browser receives: its page shows the scene from here on
        self._set_property(READY_PATH, "visible", False)

    def set_view(self, position_m: Sequence[float], target_m: Sequence[float]) -> None:
        """Point the browser's default camera from position_m at target_m (base frame, m).

        meshcat's orbit controls always turn about the scene origin, so the cell is shifted by
        -target_m under the root: the target lands on the origin and the view orbits about it.
        """
        target = np.asarray(target_m, dtype=float)
        offset = np.asarray(position_m, dtype=float) - target
        self._set_transform("/Cameras/default", np.eye(4))
        # the viewer's camera sits in a y-up frame rotated +90 deg about x: (x, y, z) -> (x, -z, y)
        local = [float(offset[0]), float(offset[2]), float(-offset[1])]
        self._set_property(CAMERA_OBJECT, "position", local)
        self._set_transform(ROOT, translation(-target))

    def _draw_piece(self, piece: Piece) -> None:
        path = f"{ROOT}/arm/frame_{piece.frame}/{piece.name}"
        material = g.MeshLambertMaterial(color=piece.colour)
        if piece.kind == "box":
            geometry: Any = g.Box(list(piece.size_m))
        elif piece.kind == "cylinder":
            geometry = g.Cylinder(piece.size_m[0], piece.size_m[1])
        else:
            assert piece.mesh is not None
            geometry = _mesh_geometry(piece.mesh)
        self._set_object(path, g.Mesh(geometry, material))
        self._set_transform(path, piece.offset)

    # ---- arm --------------------------------------------------------------------------
    def update_arm(self, q_rad: Any, gripper_opening: float | None = None) -> int:
        """Move the arm to q (rad) and the jaws to an opening 0..1; returns commands sent."""
        before = self.messages
        q = np.asarray(q_rad, dtype=float)
        if q.shape != (len(self.description.joints),) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {len(self.description.joints)} finite angles, got {q}")
        if self._q is None or np.max(np.abs(q - self._q)) > _TOL:
            frames = dh_frames(self.description, q)
            if self._frames is None:
                moved = range(len(frames))
            else:
                change = np.abs(frames - self._frames).reshape(len(frames), -1).max(axis=1)
                moved = np.flatnonzero(change > _TOL)
            for i in moved:
                self._set_transform(f"{ROOT}/arm/frame_{i}", frames[i])
            self._frames = frames
            self._q = q.copy()
            self._move_held_objects()
        if gripper_opening is not None:
            opening = float(np.clip(gripper_opening, 0.0, 1.0))
            if self._opening is None or abs(opening - self._opening) > 1e-4:
                for name, _size, pose in gripper_pieces(self.description, opening):
                    self._set_transform(f"{self.gripper_path}/{name}", pose)
                self._opening = opening
        return self.messages - before

    @property
    def tool_position_m(self) -> np.ndarray | None:
        """Where the tool is now (m), or None before the arm was drawn."""
        return None if self._frames is None else self._frames[-1][:3, 3].copy()

    # ---- tree panel -------------------------------------------------------------------
    def set_tree(self, layout: TreeLayout) -> None:
        """Draw the panel for a tree (every row idle); a no-op for the layout already shown.

        The panel hangs under the browser's camera (PANEL), top right of the screen, and is drawn
        over the scene: no part of the cell, and no frustum line, ever hides a row.
        """
        if self._layout == layout:
            return
        self._delete(PANEL)
        self._layout = layout
        self._statuses = {}
        self._row_paths = {}
        self._set_transform(PANEL, translation((PANEL_LEFT, PANEL_TOP, -PANEL_DEPTH)))
        pitch = row_pitch(len(layout.rows))
        self._draw_title(pitch, 0.85 * pitch)
        geometry = _row_geometry(layout)
        for k, (row, (x, width, height)) in enumerate(zip(layout.rows, geometry, strict=True)):
            path = f"{PANEL}/row_{k:03d}"
            self._draw_label(path, row.name, width, height, colours.STATUS_COLOURS["INVALID"])
            self._set_transform(path, translation((x, -(k + 2.5) * pitch, 0.0)))
            self._row_paths[row.id] = f"{path}/background"
            self._statuses[row.id] = "INVALID"

    def _draw_title(self, pitch: float, row_h: float) -> None:
        self._draw_label(f"{PANEL}/title", "behaviour tree", PANEL_WIDTH, row_h, (1, 1, 1))
        self._set_transform(f"{PANEL}/title", translation((PANEL_WIDTH / 2, -0.5 * pitch, 0.0)))
        legend = ("RUNNING", "SUCCESS", "FAILURE", "INVALID")
        width = PANEL_WIDTH / len(legend)
        for i, status in enumerate(legend):
            text = "idle" if status == "INVALID" else status.lower()
            path = f"{PANEL}/legend_{text}"
            self._draw_label(path, text, 0.95 * width, 0.8 * row_h, colours.STATUS_COLOURS[status])
            self._set_transform(path, translation(((i + 0.5) * width, -1.5 * pitch, 0.0)))

    def _draw_label(
        self, path: str, text: str, width: float, height: float, rgb: tuple[float, ...]
    ) -> None:
        """A label: a plain coloured card (`path`/background) with the text in front of it.

        The status colour is a property of the untextured card: browsers that connect later get
        it replayed after the card, which textured meshes (loaded asynchronously) would lose.
        Both are flat, ignore depth and are drawn last (the text after its card).
        """
        overlay = {"transparent": True, "depthTest": False, "depthWrite": False}
        card = _OverlayMesh(
            g.Box([width, height, 1e-4]),
            g.MeshBasicMaterial(color=colours.to_hex(rgb), **overlay),
            PANEL_ORDER,
        )
        self._set_object(f"{path}/background", card)
        png = _label_png(text, *_label_size_px(width, height))
        texture = g.ImageTexture(g.PngImage(png))
        material = g.MeshBasicMaterial(map=texture, side=0, **overlay)  # front only
        self._set_object(
            f"{path}/text", _OverlayMesh(g.Box([width, height, 1e-4]), material, PANEL_ORDER + 1)
        )

    def update_tree(self, statuses: Mapping[Any, Any]) -> int:
        """Recolour the rows whose status changed (keys: node id or name); returns commands."""
        if self._layout is None:
            return 0
        before = self.messages
        for row_id, status in resolve_statuses(self._layout, statuses).items():
            if self._statuses.get(row_id) != status:
                path = self._row_paths[row_id]
                self._set_property(path, "color", _rgba(colours.STATUS_COLOURS[status]))
                self._statuses[row_id] = status
        return self.messages - before

    @property
    def statuses(self) -> dict[str, str]:
        """The statuses the panel shows now, by row id."""
        return dict(self._statuses)

    # ---- world -------------------------------------------------------------------------
    def update_table(self, table: TableState) -> int:
        """Draw the table (top face at z = 0)."""
        if table == self._table:
            return 0
        before = self.messages
        size = [table.size_m[0], table.size_m[1], table.thickness_m]
        path = f"{ROOT}/world/table"
        self._set_object(path, g.Mesh(g.Box(size), g.MeshLambertMaterial(color=colours.TABLE)))
        centre = (table.centre_m[0], table.centre_m[1], -table.thickness_m / 2.0)
        self._set_transform(path, translation(centre))
        self._table = table
        return self.messages - before

    def update_objects(self, objects: Sequence[ObjectState]) -> int:
        """Add, move, recolour or remove objects; held ones ride in the gripper."""
        before = self.messages
        seen = set()
        for obj in objects:
            key = _key(obj.id)
            seen.add(key)
            path = f"{ROOT}/world/objects/{key}"
            old = self._objects.get(key)
            if old is None or _looks(old) != _looks(obj):
                self._set_object(path, _object_mesh(obj))
                self._object_poses.pop(key, None)
            self._objects[key] = obj
            self._place_object(key)
        for key in list(self._objects):
            if key not in seen:
                self._delete(f"{ROOT}/world/objects/{key}")
                del self._objects[key]
                self._object_poses.pop(key, None)
        return self.messages - before

    def _place_object(self, key: str) -> None:
        obj = self._objects[key]
        tool = self.tool_position_m
        if obj.held and tool is not None:
            pose = translation(tool)
        else:
            pose = translation((obj.x_m, obj.y_m, obj.z_m + obj.height_m / 2.0))
        old = self._object_poses.get(key)
        if old is None or not np.allclose(old, pose, atol=_TOL):
            self._set_transform(f"{ROOT}/world/objects/{key}", pose)
            self._object_poses[key] = pose

    def _move_held_objects(self) -> None:
        for key, obj in self._objects.items():
            if obj.held:
                self._place_object(key)

    def update_bins(self, bins: Sequence[BinState]) -> int:
        """Draw the bins: a coloured floor and four low walls each."""
        before = self.messages
        new = {_key(b.name): b for b in bins}
        for key in set(self._bins) - set(new):
            self._delete(f"{ROOT}/world/bins/{key}")
        for key, b in new.items():
            if self._bins.get(key) == b:
                continue
            path = f"{ROOT}/world/bins/{key}"
            self._delete(path)
            material = g.MeshLambertMaterial(
                color=colours.to_hex(colours.named_colour(b.colour)), opacity=0.55
            )
            sx, sy = b.size_m
            t = 0.004
            parts = {
                "floor": ((sx, sy, t), (0.0, 0.0, t / 2)),
                "wall_xp": ((t, sy, b.height_m), (sx / 2, 0.0, b.height_m / 2)),
                "wall_xn": ((t, sy, b.height_m), (-sx / 2, 0.0, b.height_m / 2)),
                "wall_yp": ((sx, t, b.height_m), (0.0, sy / 2, b.height_m / 2)),
                "wall_yn": ((sx, t, b.height_m), (0.0, -sy / 2, b.height_m / 2)),
            }
            for name, (size, offset) in parts.items():
                self._set_object(f"{path}/{name}", g.Mesh(g.Box(list(size)), material))
                self._set_transform(f"{path}/{name}", translation(offset))
            self._set_transform(path, translation((b.x_m, b.y_m, 0.0)))
        self._bins = new
        return self.messages - before

    # ---- camera, detections, trajectory -------------------------------------------------
    def update_camera(self, camera: CameraState) -> int:
        """Draw the camera's view pyramid down to the table."""
        if self._camera is not None and _same_camera(self._camera, camera):
            return 0
        before = self.messages
        segments = frustum_segments(camera).astype(np.float32)
        line = g.LineSegments(
            g.PointsGeometry(segments.T), g.LineBasicMaterial(color=colours.FRUSTUM)
        )
        self._set_object(f"{ROOT}/camera/frustum", line)
        self._camera = camera
        return self.messages - before

    def update_detections(self, detections: Sequence[Detection]) -> int:
        """Mark each detected position (a dot in the detected colour in a ring); hide the rest."""
        before = self.messages
        for k, det in enumerate(detections):
            path = f"{ROOT}/camera/detections/d{k:03d}"
            old = self._detections[k] if k < len(self._detections) else None
            if k >= self._markers:
                self._set_object(f"{path}/dot", g.Mesh(g.Sphere(0.006), g.MeshLambertMaterial()))
                ring = g.LineLoop(
                    g.PointsGeometry(_circle(0.016).T), g.LineBasicMaterial(color=colours.DETECTION)
                )
                self._set_object(f"{path}/ring", ring)
                self._markers += 1
            if old is None or old.colour != det.colour:
                self._set_property(f"{path}/dot", "color", _rgba(colours.named_colour(det.colour)))
            if old is None or old.position_m != det.position_m:
                self._set_transform(path, translation(det.position_m))
            if old is None:
                self._set_property(path, "visible", True)
        for k in range(len(detections), len(self._detections)):
            self._set_property(f"{ROOT}/camera/detections/d{k:03d}", "visible", False)
        self._detections = list(detections)
        return self.messages - before

    def update_trajectory(self, points_m: Any) -> int:
        """Draw the planned tool path as a polyline through points (N, 3) m; empty clears it."""
        points = np.asarray(points_m, dtype=float).reshape(-1, 3)
        if self._trajectory is not None and np.array_equal(points, self._trajectory):
            return 0
        before = self.messages
        path = f"{ROOT}/trajectory"
        if len(points) < 2:
            self._delete(path)
        else:
            line = g.Line(
                g.PointsGeometry(points.astype(np.float32).T),
                g.LineBasicMaterial(color=colours.TRAJECTORY, linewidth=3),
            )
            self._set_object(path, line)
        self._trajectory = points
        return self.messages - before


def row_pitch(n_rows: int) -> float:
    """Distance between panel rows (camera units at PANEL_DEPTH): 9 % of the half screen height,
    less when n_rows (plus title and legend) need it.

    Row k (0-based) is centred at y = -(k + 2.5) * pitch below the panel's top; the title at
    -0.5 pitch, the legend at -1.5.
    """
    return min(0.09 * _HALF_H, PANEL_HEIGHT / (n_rows + 2))


LABEL_HEIGHT_PX = 40


def _label_size_px(width_m: float, height_m: float) -> tuple[int, int]:
    return max(LABEL_HEIGHT_PX, round(LABEL_HEIGHT_PX * width_m / height_m)), LABEL_HEIGHT_PX


@functools.lru_cache(maxsize=1024)
def _label_png(text: str, width_px: int, height_px: int) -> bytes:
    return render_label(text, width_px, height_px)


def _row_geometry(layout: TreeLayout) -> list[tuple[float, float, float]]:
    """(x centre, width, height) of each row of the panel, in camera units at PANEL_DEPTH."""
    pitch = row_pitch(len(layout.rows))
    deepest = max(1, max(r.depth for r in layout.rows))
    indent = min(0.05 * PANEL_WIDTH, 0.25 * PANEL_WIDTH / deepest)
    rows = []
    for row in layout.rows:
        width = PANEL_WIDTH - indent * row.depth
        rows.append((indent * row.depth + width / 2.0, width, 0.85 * pitch))
    return rows


def prepare_labels(layout: TreeLayout) -> None:
    """Render (and cache) the label images of a layout's rows now, on the caller's thread."""
    for row, (_x, width, height) in zip(layout.rows, _row_geometry(layout), strict=True):
        _label_png(row.name, *_label_size_px(width, height))


def apply_state(scene: Scene, state: Mapping[str, Any]) -> None:
    """Apply one frame of raw state (the newest value of each kind that changed) to a scene.

    Kinds (see STATE_KINDS): "robot" (q rad, gripper opening 0..1 or None), "layout" (a
    TreeLayout), "statuses" (by node id or name), "table", "bins", "objects", "camera",
    "detections", "trajectory" ((N, 3) m). The layout goes before the statuses and the arm before
    the objects, so a held object rides at the new tool position. Unknown kinds are an error.
    """
    unknown = set(state) - set(STATE_KINDS)
    if unknown:
        raise ValueError(f"unknown kinds of view state: {sorted(unknown)}")
    if "table" in state:
        scene.update_table(state["table"])
    if "layout" in state:
        scene.set_tree(state["layout"])
    if "robot" in state:
        q, opening = state["robot"]
        scene.update_arm(q, opening)
    if "statuses" in state:
        scene.update_tree(state["statuses"])
    if "bins" in state:
        scene.update_bins(state["bins"])
    if "objects" in state:
        scene.update_objects(state["objects"])
    if "camera" in state:
        scene.update_camera(state["camera"])
    if "detections" in state:
        scene.update_detections(state["detections"])
    if "trajectory" in state:
        scene.update_trajectory(state["trajectory"])


def _circle(radius_m: float, n: int = 24) -> np.ndarray:
    angles = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack([radius_m * np.cos(angles), radius_m * np.sin(angles), 0 * angles], 1).astype(
        np.float32
    )


def _looks(obj: ObjectState) -> tuple:
    return (obj.colour, obj.shape, obj.size_m, obj.height_m)


def _object_mesh(obj: ObjectState) -> g.Mesh:
    material = g.MeshLambertMaterial(color=colours.to_hex(colours.named_colour(obj.colour)))
    if obj.shape == "cylinder":
        cylinder = g.Cylinder(obj.height_m, obj.size_m / 2.0)
        return _RotatedMesh(cylinder, material)
    return g.Mesh(g.Box([obj.size_m, obj.size_m, obj.height_m]), material)


class _OverlayMesh(g.Mesh):
    """A mesh drawn in the given order among the transparent objects (three.js renderOrder)."""

    def __init__(self, geometry: Any, material: Any, order: int):
        super().__init__(geometry, material)
        self.order = order

    def lower(self) -> dict:
        data = super().lower()
        data["object"]["renderOrder"] = self.order
        return data


class _RotatedMesh(g.Mesh):
    """A mesh whose geometry stands along z (three.js cylinders stand along y)."""

    def lower(self) -> dict:
        data = super().lower()
        data["object"]["matrix"] = [1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1]
        return data


def _same_camera(a: CameraState, b: CameraState) -> bool:
    return (
        a.width_px == b.width_px
        and a.height_px == b.height_px
        and np.allclose(a.pose, b.pose)
        and np.allclose(a.matrix, b.matrix)
    )


def _mesh_geometry(mesh: LinkMesh) -> Any:
    if mesh.format == "stl":
        return g.StlMeshGeometry.from_file(str(mesh.path))
    if mesh.format == "obj":
        return g.ObjMeshGeometry.from_file(str(mesh.path))
    return g.DaeMeshGeometry.from_file(str(mesh.path))


__all__ = ["PANEL", "ROOT", "STATE_KINDS", "Scene", "Sink", "apply_state"]
