"""The live view in a real browser: headless chromium draws the arm and the tree panel.

Chromium is driven over the DevTools protocol (tornado's websocket client, which meshcat already
brings). The scene is checked from screenshots: the arm's orange and the panel's rows are where
the default camera projects them, and both change when the arm moves and the statuses change.
CI installs Debian's chromium (scripts/test-all); elsewhere the test skips without it.
"""

from __future__ import annotations

import asyncio
import base64
import json
import math
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import cv2
import numpy as np
import py_trees
import pytest

from arborist.robot import RobotDescription
from arborist.view import LiveView
from arborist.view.arm_model import dh_frames
from arborist.view.scene import (
    _HALF_H,
    CAMERA_POSITION_M,
    CAMERA_TARGET_M,
    FOV_DEG,
    PANEL_LEFT,
    PANEL_TOP,
    PANEL_WIDTH,
    row_pitch,
)

ROBOT = RobotDescription.default()
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SIZE = (1280, 800)

pytestmark = pytest.mark.skipif(
    CHROMIUM is None and not os.environ.get("CI"),
    reason="chromium is not installed (scripts/test-all installs it)",
)


class Chromium:
    """Headless chromium on one page, screenshots through the DevTools protocol."""

    def __init__(self, url: str):
        assert CHROMIUM, "chromium is missing: scripts/test-all installs Debian's chromium"
        self.profile = tempfile.mkdtemp(prefix="arborist-chromium-")
        self.proc = subprocess.Popen(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--hide-scrollbars",
                "--disable-dev-shm-usage",
                "--remote-debugging-port=0",
                f"--user-data-dir={self.profile}",
                f"--window-size={SIZE[0]},{SIZE[1]}",
                url,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        port = self._devtools_port()
        page = self._page(port)
        self.loop = asyncio.new_event_loop()
        self.ws = self.loop.run_until_complete(self._connect(page["webSocketDebuggerUrl"]))
        self.calls = 0
        self.call(
            "Emulation.setDeviceMetricsOverride",
            width=SIZE[0],
            height=SIZE[1],
            deviceScaleFactor=1,
            mobile=False,
        )

    def _devtools_port(self) -> int:
        port_file = Path(self.profile) / "DevToolsActivePort"
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited with {self.proc.returncode}")
            if port_file.is_file() and port_file.read_text().strip():
                return int(port_file.read_text().split()[0])
            time.sleep(0.05)
        raise RuntimeError("chromium did not open its DevTools port")

    @staticmethod
    def _page(port: int) -> dict:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as reply:
                pages = [t for t in json.load(reply) if t["type"] == "page"]
            if pages:
                return pages[0]
            time.sleep(0.05)
        raise RuntimeError("chromium has no page")

    @staticmethod
    async def _connect(url: str):
        from tornado.websocket import websocket_connect

        return await websocket_connect(url, max_message_size=1 << 28)

    def call(self, method: str, **params) -> dict:
        self.calls += 1
        ident = self.calls

        async def exchange():
            await self.ws.write_message(
                json.dumps({"id": ident, "method": method, "params": params})
            )
            while True:
                message = await asyncio.wait_for(self.ws.read_message(), 15)
                if message is None:
                    raise RuntimeError("DevTools connection closed")
                reply = json.loads(message)
                if reply.get("id") == ident:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply["result"]

        return self.loop.run_until_complete(exchange())

    def screenshot(self) -> np.ndarray:
        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)

    def close(self) -> None:
        self.ws.close()
        self.loop.close()
        self.proc.terminate()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        shutil.rmtree(self.profile, ignore_errors=True)


def project(points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Base-frame points (N, 3) -> pixels (N, 2) through the view's default camera."""
    eye = np.asarray(CAMERA_POSITION_M, float)
    forward = np.asarray(CAMERA_TARGET_M, float) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.asarray(points, float) - eye
    depth = rel @ forward
    f = 1.0 / math.tan(math.radians(FOV_DEG) / 2)
    x = (rel @ right) / depth * f / (width / height)
    y = (rel @ up) / depth * f
    return np.stack([(x + 1) / 2 * width, (1 - y) / 2 * height], axis=1)


def panel_px(top: float, bottom: float, width: int, height: int) -> np.ndarray:
    """Pixel corners of the panel between `top` and `bottom` (camera units below its top edge):
    the panel hangs under the camera, so this holds however the camera moves."""
    xs = np.array([PANEL_LEFT, PANEL_LEFT + PANEL_WIDTH]) / _HALF_H / (width / height)
    ys = (PANEL_TOP - np.array([top, bottom])) / _HALF_H
    return np.array([[(x + 1) / 2 * width, (1 - y) / 2 * height] for x in xs for y in ys])


def box(pixels: np.ndarray, margin: int, shape: tuple) -> tuple[slice, slice]:
    lo = np.floor(pixels.min(axis=0)).astype(int) - margin
    hi = np.ceil(pixels.max(axis=0)).astype(int) + margin
    return (
        slice(max(lo[1], 0), min(hi[1], shape[0])),
        slice(max(lo[0], 0), min(hi[0], shape[1])),
    )


def orange_mask(image: np.ndarray) -> np.ndarray:
    """The arm's links (0xE07020, lit): red high, green about half of it, blue low.

    The panel's amber (running) has green at 0.72 of red, so it does not count.
    """
    b, g, r = (image[..., i].astype(int) for i in range(3))
    return (r > 100) & (g < 0.62 * r) & (g > 0.3 * r) & (g - b > 20)


def status_mask(image: np.ndarray, bgr: tuple[int, int, int]) -> np.ndarray:
    return np.all(np.abs(image.astype(int) - np.array(bgr)) < 40, axis=-1)


GREEN = (77, 204, 64)  # SUCCESS (0.25, 0.80, 0.30) as BGR
RED = (46, 51, 230)  # FAILURE
AMBER = (26, 184, 255)  # RUNNING
GREY = (184, 184, 184)  # INVALID (idle)


def wait_for(browser: Chromium, ready, timeout_s: float = 15.0) -> np.ndarray:
    """Screenshot until `ready(image)` holds (the page loads, connects and renders)."""
    deadline = time.monotonic() + timeout_s
    while True:
        image = browser.screenshot()
        if ready(image) or time.monotonic() > deadline:
            return image
        time.sleep(0.2)


def test_arm_and_tree_panel_are_drawn_and_follow_the_state(tmp_path):
    root = py_trees.composites.Sequence(
        "Sort everything",
        memory=True,
        children=[
            py_trees.behaviours.Success("home"),
            py_trees.behaviours.Failure("grasp"),
            py_trees.behaviours.Running("place"),
        ],
    )
    q_a = np.array([-0.6, 0.9, 0.3])
    q_b = np.array([0.7, 0.3, -0.4])
    view = LiveView(ROBOT)
    url = view.start()
    browser = None
    try:
        view.set_tree(root)
        view.publish_tree({"place": "RUNNING"})  # set before any browser connects
        view.publish_robot(q_a, 1.0)
        assert view.flush()
        browser = Chromium(url)
        w, h = SIZE
        arm_a = project(dh_frames(ROBOT, q_a)[:, :3, 3], w, h)
        arm_b = project(dh_frames(ROBOT, q_b)[:, :3, 3], w, h)
        arm_region = box(np.vstack([arm_a, arm_b]), 40, (h, w))
        pitch = row_pitch(4)
        corners = panel_px(2.0 * pitch, 6.0 * pitch, w, h)  # the 4 rows, below title and legend
        panel_region = box(corners, 2, (h, w))

        def arm_drawn(image):
            return orange_mask(image[arm_region]).sum() > 500

        before = wait_for(browser, arm_drawn)
        cv2.imwrite(str(tmp_path / "before.png"), before)
        assert before.shape[:2] == (h, w)
        arm_before = orange_mask(before[arm_region])
        assert arm_before.sum() > 500, f"no arm in the region; see {tmp_path / 'before.png'}"
        assert orange_mask(before).sum() < 1.5 * arm_before.sum()  # the arm is where projected
        panel_before = before[panel_region]
        assert status_mask(panel_before, GREY).sum() > 1500  # idle rows
        assert status_mask(panel_before, AMBER).sum() > 500  # replayed to the late browser
        assert (panel_before.max(axis=-1) < 60).sum() > 200  # their dark label text
        for colour in (GREEN, RED):
            assert status_mask(panel_before, colour).sum() < 100

        root.tick_once()  # home succeeds, grasp fails, so the sequence fails
        view.publish_tree(root)
        view.publish_robot(q_b, 0.0)
        assert view.flush()

        def changed(image):
            return status_mask(image[panel_region], GREEN).sum() > 500

        after = wait_for(browser, changed)
        cv2.imwrite(str(tmp_path / "after.png"), after)
        panel_after = after[panel_region]
        assert status_mask(panel_after, GREEN).sum() > 500, f"see {tmp_path / 'after.png'}"
        assert status_mask(panel_after, RED).sum() > 500
        arm_after = orange_mask(after[arm_region])
        assert arm_after.sum() > 500
        moved = np.logical_xor(arm_before, arm_after).sum()
        assert moved > 0.5 * arm_before.sum()
        centre_before = np.argwhere(arm_before).mean(axis=0)
        centre_after = np.argwhere(arm_after).mean(axis=0)
        # base yaw from -0.6 to +0.7 rad swings the arm across the image
        assert np.linalg.norm(centre_after - centre_before) > 20
    finally:
        if browser is not None:
            browser.close()
        view.close()
