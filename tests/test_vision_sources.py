"""Camera sources: image folders, video files, the sim camera, and clear errors for bad specs."""

import cv2
import numpy as np
import pytest

from arborist.vision import (
    CameraError,
    CameraSource,
    EndOfStreamError,
    ImageFolderSource,
    open_camera,
)
from arborist.world import WORLDS_DIR, SimCamera, load_world


def _frames(n):
    return [np.full((48, 64, 3), 40 * i, np.uint8) for i in range(n)]


def test_image_folder_reads_in_name_order_then_ends(tmp_path):
    for i, frame in enumerate(_frames(3)):
        cv2.imwrite(str(tmp_path / f"img_{i:02d}.png"), frame)
    (tmp_path / "notes.txt").write_text("not an image")
    with open_camera(tmp_path) as cam:
        assert isinstance(cam, CameraSource)
        assert [int(cam.read()[0, 0, 0]) for _ in range(3)] == [0, 40, 80]
        with pytest.raises(EndOfStreamError, match="all 3 images read"):
            cam.read()


def test_image_folder_can_loop(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), _frames(2)[1])
    source = ImageFolderSource(tmp_path, loop=True)
    assert all(int(source.read()[0, 0, 0]) == 40 for _ in range(3))


def test_video_file_frames_then_end(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 48))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for frame in _frames(4):
        writer.write(frame)
    writer.release()
    with open_camera(str(path)) as cam:
        frames = [cam.read() for _ in range(4)]
        assert frames[0].shape == (48, 64, 3)
        assert frames[3].mean() > frames[1].mean()
        with pytest.raises(EndOfStreamError):
            cam.read()


def test_sim_camera_source_renders_the_world():
    world = load_world(WORLDS_DIR / "default.yaml")
    with open_camera("sim", world=world, seed=4) as cam:
        assert isinstance(cam, SimCamera)
        assert cam.read().shape == (480, 640, 3)


@pytest.mark.parametrize(
    "spec, message",
    [
        ("sim", "needs a world"),
        ("/no/such/file.avi", "no such file or folder"),
        (True, "spec must be"),
        ("/dev/video987", "cannot open"),
    ],
)
def test_bad_specs_are_clear_errors(spec, message):
    with pytest.raises(CameraError, match=message):
        open_camera(spec)


def test_empty_folder_and_undecodable_image(tmp_path):
    with pytest.raises(CameraError, match="no images"):
        open_camera(tmp_path)
    (tmp_path / "broken.png").write_bytes(b"\x89PNG not really")
    with pytest.raises(CameraError, match="cannot decode"):
        open_camera(tmp_path).read()
