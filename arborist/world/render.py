"""The simulated camera: renders a World through a PinholeCamera with OpenCV polygon drawing.

Static parts (table with its lighting, bins, checkerboard) are drawn once into a background; each
frame copies it, paints the free objects far-to-near (projected faces with cv2.fillConvexPoly,
anti-aliased, sub-pixel), and adds seeded sensor noise. Lighting is a point light above the table
with an ambient floor, applied per table pixel and per object face, so brightness varies across
the image as under a real lamp.
"""

from __future__ import annotations

import copy
import math

import msgspec
import numpy as np  # OpenCV is imported where it is used: loading this module must stay cheap

from arborist.palette import PALETTE_RGB
from arborist.vision.camera_model import PinholeCamera
from arborist.world.model import Bin, Checkerboard, World, WorldError, WorldObject

_FLOOR_RGB = (60, 60, 60)
_BIN_RGB = (95, 95, 100)
_BIN_INSIDE_RGB = (70, 70, 75)
_SHIFT = 4  # sub-pixel bits for cv2 polygon drawing
_SCALE = float(1 << _SHIFT)
_CYLINDER_SIDES = 24
_NOISE_MARGIN = 64  # px: frames take noise windows at random offsets within this margin


class RenderSettings(msgspec.Struct, frozen=True):
    """Sensor noise (grey levels, 1 sigma), lighting (ambient 0..1, light position m) and seed."""

    noise_sigma: float = 3.0
    ambient: float = 0.55
    light_position_m: tuple[float, float, float] = (0.10, -0.15, 0.60)
    seed: int = 0

    def __post_init__(self) -> None:
        if not (self.noise_sigma >= 0 and 0 <= self.ambient <= 1 and self.light_position_m[2] > 0):
            raise WorldError(
                "render settings: need noise_sigma >= 0, 0 <= ambient <= 1 and a light above "
                f"the table, got {self}"
            )


def object_rgb(obj: WorldObject) -> tuple[int, int, int]:
    """The surface colour an object is drawn with."""
    if obj.rgb is not None:
        return obj.rgb
    if obj.colour not in PALETTE_RGB:
        raise WorldError(
            f"object '{obj.name}': colour '{obj.colour}' has no built-in look; give it "
            f"rgb: [r, g, b] or use one of {sorted(PALETTE_RGB)}"
        )
    return PALETTE_RGB[obj.colour]


def _prism(obj: WorldObject) -> tuple[np.ndarray, int]:
    """World vertices (2n, 3) of an object: n bottom then n top; and n."""
    if obj.shape == "cube":
        half = obj.size_m / 2
        angles = obj.yaw_rad + np.array([0.25, 0.75, 1.25, 1.75]) * math.pi
        radius = half * math.sqrt(2.0)
    else:
        angles = obj.yaw_rad + np.arange(_CYLINDER_SIDES) * (2 * math.pi / _CYLINDER_SIDES)
        radius = obj.size_m / 2
    ring = np.column_stack([np.cos(angles), np.sin(angles)]) * radius + obj.position_m
    n = len(ring)
    bottom = np.column_stack([ring, np.zeros(n)])
    top = np.column_stack([ring, np.full(n, obj.height_m)])
    return np.vstack([bottom, top]), n


class Scene(msgspec.Struct, frozen=True):
    """A frozen view for one frame: the visible objects and the noise window's offset (px)."""

    objects: tuple[WorldObject, ...]
    noise_offset: tuple[int, int]


class SimCamera:
    """A seeded synthetic camera looking at a World; `read()` returns a BGR frame like a webcam.

    The world is read at each frame, so moving or held objects show as they are now. Call
    `refresh_background()` after changing bins or the checkerboard.
    """

    def __init__(
        self,
        world: World,
        camera: PinholeCamera,
        settings: RenderSettings | None = None,
        *,
        show_checkerboard: bool = True,
    ) -> None:
        self.world = world
        self.camera = camera
        self.settings = settings or RenderSettings()
        self.show_checkerboard = show_checkerboard
        self._rng = np.random.default_rng(self.settings.seed)
        self._light = np.asarray(self.settings.light_position_m, float)
        self._noise = self._noise_field()
        self.refresh_background()

    # -- lighting ---------------------------------------------------------------------------
    def _brightness(self, points_m: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Lambert shading with inverse-square falloff, 1.0 on the table right under the light."""
        to_light = self._light - np.asarray(points_m, float).reshape(-1, 3)
        dist = np.linalg.norm(to_light, axis=1)
        cosine = np.clip(to_light @ normal / dist, 0.0, None)
        falloff = (self._light[2] / dist) ** 2
        ambient = self.settings.ambient
        return ambient + (1 - ambient) * cosine * falloff

    @staticmethod
    def _bgr(rgb: tuple[int, int, int], brightness: float) -> tuple[float, float, float]:
        r, g, b = (min(255.0, c * brightness) for c in rgb)
        return (b, g, r)

    def _fill(self, image: np.ndarray, pixels: np.ndarray, colour: tuple[float, float, float]):
        import cv2

        pts = np.round(pixels * _SCALE).astype(np.int32)
        cv2.fillConvexPoly(image, pts, colour, cv2.LINE_AA, _SHIFT)

    # -- static background ------------------------------------------------------------------
    def refresh_background(self) -> None:
        """Redraw the table, bins and checkerboard (call after changing them).

        Table coordinates and lighting are smooth over the image, so they are computed on a grid
        of every 4th pixel and interpolated; the table's edge stays sub-pixel sharp.
        """
        import cv2

        cam = self.camera
        h, w = cam.height_px, cam.width_px
        step = 4
        rows, cols = -(-h // step), -(-w // step)
        # cv2.resize samples input k at output pixel (k + 0.5) * step - 0.5; OpenCV pixel centres
        # are at integer coordinates
        v, u = np.mgrid[0:rows, 0:cols] * float(step) + (step - 1) / 2
        rays = cam.rays(np.column_stack([u.ravel(), v.ravel()]))
        origin = cam.position_m
        down = rays[:, 2] < -1e-9
        scale = np.where(down, -origin[2] / np.where(down, rays[:, 2], -1.0), 1e3)
        points = origin + rays * scale[:, None]
        light = self._brightness(points, np.array([0.0, 0.0, 1.0]))
        coarse = np.column_stack([points[:, :2], light]).reshape(rows, cols, 3).astype(np.float32)
        fine = cv2.resize(coarse, (cols * step, rows * step), interpolation=cv2.INTER_LINEAR)
        fine = fine[:h, :w]
        x, y, light = fine[..., 0], fine[..., 1], fine[..., 2]
        table = self.world.table.region
        on_table = (
            (x >= table.x_m[0]) & (x <= table.x_m[1]) & (y >= table.y_m[0]) & (y <= table.y_m[1])
        )
        table_bgr = np.asarray(self.world.table.rgb[::-1], np.float32)
        rgb = np.where(
            on_table[..., None], table_bgr * light[..., None], np.asarray(_FLOOR_RGB, np.float32)
        )
        image = np.clip(rgb, 0, 255).astype(np.uint8)
        if self.show_checkerboard and self.world.checkerboard is not None:
            self._draw_board(image, self.world.checkerboard)
        for bin_ in self.world.bins:
            self._draw_bin(image, bin_)
        self._background = image

    def _visible(self, points_m: np.ndarray) -> bool:
        return bool(np.all(self.camera.to_camera(points_m)[:, 2] > 1e-3))

    def _draw_board(self, image: np.ndarray, board: Checkerboard) -> None:
        s = board.square_m
        up = np.array([0.0, 0.0, 1.0])
        margin = np.array(
            [
                [-2 * s, -2 * s],
                [(board.columns + 1) * s, -2 * s],
                [(board.columns + 1) * s, (board.rows + 1) * s],
                [-2 * s, (board.rows + 1) * s],
            ]
        )
        corners = board.to_world(margin)
        if not self._visible(corners):
            return
        centre = corners.mean(axis=0)
        self._fill(
            image,
            self.camera.project(corners),
            self._bgr((250, 250, 250), float(self._brightness(centre, up)[0])),
        )
        unit = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
        for i in range(board.columns + 1):
            for j in range(board.rows + 1):
                if (i + j) % 2:
                    continue
                square = board.to_world((unit + np.array([i - 1, j - 1])) * s)
                shade = float(self._brightness(square.mean(axis=0), up)[0])
                self._fill(image, self.camera.project(square), self._bgr((25, 25, 25), shade))

    def _draw_bin(self, image: np.ndarray, bin_: Bin) -> None:
        import cv2

        hx, hy = bin_.size_m[0] / 2, bin_.size_m[1] / 2
        cx, cy = bin_.position_m
        ring = np.array(
            [[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy], [cx - hx, cy + hy]]
        )
        bottom = np.column_stack([ring, np.zeros(4)])
        top = np.column_stack([ring, np.full(4, bin_.height_m)])
        if not self._visible(np.vstack([bottom, top])):
            return
        outline = self.camera.project(np.vstack([bottom, top])).astype(np.float32)
        hull = cv2.convexHull(outline).reshape(-1, 2)
        shade = float(self._brightness(top.mean(axis=0), np.array([0.0, 0.0, 1.0]))[0])
        self._fill(image, hull, self._bgr(_BIN_RGB, shade))
        inset = (ring - [cx, cy]) * 0.85 + [cx, cy]
        inner = np.column_stack([inset, np.full(4, bin_.height_m)])
        self._fill(image, self.camera.project(inner), self._bgr(_BIN_INSIDE_RGB, shade))

    # -- per frame ----------------------------------------------------------------------------
    def _noise_field(self) -> tuple[np.ndarray, np.ndarray]:
        """One noise image larger than a frame; each frame adds a random window of it."""
        shape = (self.camera.height_px + _NOISE_MARGIN, self.camera.width_px + _NOISE_MARGIN, 3)
        noise = self._rng.standard_normal(shape, dtype=np.float32) * self.settings.noise_sigma
        positive = np.clip(np.rint(noise), 0, 255).astype(np.uint8)
        negative = np.clip(np.rint(-noise), 0, 255).astype(np.uint8)
        return positive, negative

    def _draw_object(self, image: np.ndarray, obj: WorldObject) -> None:
        import cv2

        vertices, n = _prism(obj)
        if not self._visible(vertices):
            return
        pixels = self.camera.project(vertices)
        rgb = object_rgb(obj)
        eye = self.camera.position_m
        centre = np.array([obj.position_m[0], obj.position_m[1], obj.height_m / 2])
        toward = eye[:2] - obj.position_m
        toward = toward / max(np.linalg.norm(toward), 1e-9)
        side_normal = np.array([toward[0], toward[1], 0.0])
        hull = cv2.convexHull(pixels.astype(np.float32)).reshape(-1, 2)
        self._fill(image, hull, self._bgr(rgb, float(self._brightness(centre, side_normal)[0])))
        if obj.shape == "cube":
            for k in range(n):
                a, b = k, (k + 1) % n
                face = vertices[[a, b, b + n, a + n]]
                face_centre = face.mean(axis=0)
                normal = np.array([*(face_centre[:2] - obj.position_m), 0.0])
                normal /= np.linalg.norm(normal)
                if normal @ (eye - face_centre) <= 0:
                    continue
                shade = float(self._brightness(face_centre, normal)[0])
                self._fill(image, pixels[[a, b, b + n, a + n]], self._bgr(rgb, shade))
        top_centre = np.array([obj.position_m[0], obj.position_m[1], obj.height_m])
        if eye[2] > obj.height_m:
            shade = float(self._brightness(top_centre, np.array([0.0, 0.0, 1.0]))[0])
            self._fill(image, pixels[n:], self._bgr(rgb, shade))

    def snapshot(self) -> Scene:
        """What the camera sees now, frozen: copies of the visible objects and the noise this
        frame gets, so that `render(scene)` is a pure function (any thread, same picture)."""
        objects = []
        for obj in self.world.visible_objects():
            frozen = copy.copy(obj)
            frozen.position_m = obj.position_m.copy()
            objects.append(frozen)
        return Scene(tuple(objects), self._noise_offset())

    def _noise_offset(self) -> tuple[int, int]:
        if self.settings.noise_sigma <= 0:
            return (0, 0)
        dy, dx = (int(v) for v in self._rng.integers(0, _NOISE_MARGIN, 2))
        return (dy, dx)

    def render(self, scene: Scene | None = None) -> np.ndarray:
        """One BGR frame (height_px, width_px, 3) uint8 of the world as it is now, or of a
        `snapshot()` taken earlier."""
        import cv2

        scene = scene if scene is not None else self.snapshot()
        image = self._background.copy()
        eye = self.camera.position_m
        objects = scene.objects
        order = sorted(
            objects, key=lambda o: -float(np.linalg.norm(eye - [*o.position_m, o.height_m / 2]))
        )
        for obj in order:
            self._draw_object(image, obj)
        if self.settings.noise_sigma > 0:
            dy, dx = scene.noise_offset
            h, w = image.shape[:2]
            positive, negative = (n[dy : dy + h, dx : dx + w] for n in self._noise)
            cv2.add(image, positive, dst=image)
            cv2.subtract(image, negative, dst=image)
        return image

    def read(self) -> np.ndarray:
        """A frame, as a camera source returns it."""
        return self.render()

    def close(self) -> None:
        """Nothing to release; present so SimCamera works as a camera source."""

    def __enter__(self) -> SimCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
