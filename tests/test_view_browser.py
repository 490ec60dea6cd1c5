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
import sys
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

    def __init__(self, url: str, size: tuple[int, int] = SIZE):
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
                f"--window-size={size[0]},{size[1]}",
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
            width=size[0],
            height=size[1],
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


def wait_for(browser: Chromium, ready, timeout_s: float = 60.0) -> np.ndarray:
    """Screenshot until `ready(image)` holds (the page loads, connects and renders). It returns
    as soon as it holds: the timeout only bounds a failure, so it is generous (software WebGL
    on a loaded 2-core machine draws slowly)."""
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

        def labels_drawn(image):  # the text is a PNG texture: the browser decodes it later
            return (image[panel_region].max(axis=-1) < 60).sum() > 200

        frames = []
        before = wait_for(
            browser,
            lambda image: frames.append(image) or (arm_drawn(image) and labels_drawn(image)),
        )
        for k, frame in enumerate(frames):  # the scene shows only once drawn: blank before
            blank = (frame.min(axis=-1) > 245).mean() > 0.98
            cv2.imwrite(str(tmp_path / f"paint-{k}.png"), frame)
            assert blank or arm_drawn(frame), f"a half-drawn first paint: {tmp_path}/paint-{k}.png"
        cv2.imwrite(str(tmp_path / "before.png"), before)
        assert before.shape[:2] == (h, w)
        arm_before = orange_mask(before[arm_region])
        assert arm_before.sum() > 500, f"no arm in the region; see {tmp_path / 'before.png'}"
        assert orange_mask(before).sum() < 1.5 * arm_before.sum()  # the arm is where projected
        panel_before = before[panel_region]
        assert status_mask(panel_before, GREY).sum() > 1500  # idle rows
        assert status_mask(panel_before, AMBER).sum() > 500  # replayed to the late browser
        assert labels_drawn(before), f"no label text on the rows; see {tmp_path / 'before.png'}"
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


# ---- whole runs, as a user meets them: `arborist run` and `arborist replay` ---------------------

ROOT_DIR = Path(__file__).resolve().parents[1]
SORT = ROOT_DIR / "missions/sort.yaml"


def _arborist(*args: str, cwd: Path) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "ARBORIST_NO_VIEW"}
    return subprocess.Popen(
        [sys.executable, "-m", "arborist", *args],
        cwd=cwd,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _view_url(proc: subprocess.Popen, timeout_s: float = 60.0) -> str:
    """The URL a command prints as 'live view: URL' (its other lines are skipped)."""
    import select

    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stdout], [], [], 1.0)
        if ready:
            line = proc.stdout.readline()
            if line.startswith("live view: "):
                return line.split()[-1]
            if not line and proc.poll() is not None:
                break
    proc.kill()
    raise AssertionError(f"no live view URL: {proc.communicate()[1]}")


def _end(proc: subprocess.Popen) -> tuple[int, str, str]:
    """SIGINT (what Ctrl-C sends) ends a hold; the exit status and the output."""
    import signal

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    return proc.returncode, out, err


def saturated_colours(image: np.ndarray) -> np.ndarray:
    """The arm's orange and the bins' and objects' yellow, green (not the sky's blue)."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    hue, sat, val = (hsv[..., i].astype(int) for i in range(3))
    return (sat > 110) & (val > 80) & (hue < 80)


def label_text(image: np.ndarray) -> np.ndarray:
    """The labels' black text."""
    return image.max(axis=-1) < 70


def test_a_live_run_frames_the_cell_and_shows_every_tree_row(tmp_path):
    proc = _arborist("run", str(SORT), "--report", str(tmp_path / "sort.json"), "--hold", "120",
                     cwd=tmp_path)  # fmt: skip
    browser = None
    try:
        url = _view_url(proc)
        browser = Chromium(url, (1280, 800))
        w, h = 1280, 800
        n_rows = 15
        pitch = row_pitch(n_rows)
        rows = [box(panel_px((k + 2) * pitch, (k + 3) * pitch, w, h), -3, (h, w))
                for k in range(n_rows)]  # fmt: skip
        legend = box(panel_px(pitch, 2 * pitch, w, h), -3, (h, w))

        def drawn(image):  # every row, the legend, and the root's success: the run has ended
            root = status_mask(image[rows[0]], GREEN)
            return (
                all(label_text(image[r]).sum() > 40 for r in rows)
                and status_mask(image[legend], RED).sum() > 100
                and root.sum() > 0.3 * root.size
            )

        image = wait_for(browser, drawn, 60)
        cv2.imwrite(str(tmp_path / "live.png"), image)
        for k, region in enumerate(rows):  # each row: its card and its label's text
            text = label_text(image[region]).sum()
            assert text > 40, f"row {k} has no label text; see {tmp_path / 'live.png'}"
            card = status_mask(image[region], GREEN) | status_mask(image[region], GREY)
            assert card.sum() > 0.3 * card.size, f"row {k} has no card; see {tmp_path}/live.png"
        panel_left = int(panel_px(0, 0, w, h)[:, 0].min())
        cell = saturated_colours(image[:, :panel_left])
        columns = np.flatnonzero(cell.sum(axis=0) > 3)
        span = columns.max() - columns.min()
        assert span >= 0.40 * w, f"the cell spans {span} px of {w}; see {tmp_path}/live.png"
    finally:
        if browser is not None:
            browser.close()
        code, out, err = _end(proc)
    assert code == 0, err
    assert "success" in out and "live view kept up" in out


def test_a_replay_without_world_draws_the_objects_moving(tmp_path):
    made = subprocess.run(
        [sys.executable, "-m", "arborist", "run", str(SORT), "--no-view", "--report", "sort.json"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert made.returncode == 0, made.stderr
    proc = _arborist("replay", "sort.json", "--speed", "2", "--hold", cwd=tmp_path)
    browser = None
    try:
        url = _view_url(proc)
        browser = Chromium(url, (1280, 800))
        w, h = 1280, 800
        corners = np.array([[x, y, 0.015] for x in (0.11, 0.27) for y in (-0.13, 0.13)])
        quad = cv2.convexHull(project(corners, w, h).astype(np.int32))
        table = np.zeros((h, w), np.uint8)
        cv2.fillConvexPoly(table, quad, 1)

        def on_table(image):
            return int((saturated_colours(image) & (table > 0)).sum())

        def arm(image):
            return orange_mask(image).sum() > 500

        first = wait_for(browser, lambda image: arm(image) and on_table(image) > 300, 30)
        cv2.imwrite(str(tmp_path / "replay-start.png"), first)
        before = on_table(first)
        assert before > 300, f"no objects on the table; see {tmp_path}/replay-start.png"
        deadline = time.monotonic() + 90
        while "replayed" not in (line := proc.stdout.readline()):
            assert line and time.monotonic() < deadline, proc.communicate()[1]
        frames = int(line.rsplit("(", 1)[1].split()[0])
        last = wait_for(browser, lambda image: on_table(image) < 0.3 * before, 10)
        cv2.imwrite(str(tmp_path / "replay-end.png"), last)
        assert frames > 100
        assert on_table(last) < 0.3 * before, f"objects stayed; see {tmp_path}/replay-end.png"
    finally:
        if browser is not None:
            browser.close()
        code, _out, err = _end(proc)
    assert code == 130, err  # replay --hold ends only by Ctrl-C
    assert "live view stopped" not in err
