"""The simulated camera and moving objects: seeded frames, held objects hidden, bouncing motion."""

import numpy as np
import pytest

from arborist.world import (
    WORLDS_DIR,
    RenderSettings,
    SimCamera,
    WorldError,
    default_camera_path,
    load_sim_camera,
    load_world,
)


@pytest.fixture
def camera():
    return load_sim_camera(default_camera_path())[0]


def test_frames_are_seeded(camera):
    world = load_world(WORLDS_DIR / "default.yaml")
    first = [SimCamera(world, camera, RenderSettings(seed=5)).render() for _ in range(2)]
    other = SimCamera(world, camera, RenderSettings(seed=6)).render()
    assert np.array_equal(first[0], first[1])
    assert not np.array_equal(first[0], other)


def test_noise_and_uneven_lighting(camera):
    world = load_world(WORLDS_DIR / "empty.yaml")
    clean = SimCamera(world, camera, RenderSettings(noise_sigma=0.0)).render().astype(float)
    noisy = SimCamera(world, camera, RenderSettings(noise_sigma=4.0)).render().astype(float)
    assert 2.5 < np.std(noisy - clean) < 5.0
    table = clean[200:280, 200:440].mean(axis=2)
    assert table.max() - table.min() > 10  # brighter under the lamp, darker away from it


def test_held_objects_are_not_drawn(camera):
    world = load_world(WORLDS_DIR / "default.yaml")
    sim = SimCamera(world, camera, RenderSettings(noise_sigma=0.0))
    with_all = sim.render()
    empty = SimCamera(
        load_world(WORLDS_DIR / "default.yaml"), camera, RenderSettings(noise_sigma=0.0)
    )
    for obj in empty.world.objects:
        obj.held = True
    for obj in world.objects:
        obj.held = True
    assert not np.array_equal(with_all, sim.render())
    assert np.array_equal(sim.render(), empty.render())


def test_unknown_colour_needs_rgb(camera):
    world = load_world(WORLDS_DIR / "default.yaml")
    world.objects[0].colour = "teal"
    with pytest.raises(WorldError, match=r"teal.*rgb"):
        SimCamera(world, camera).render()
    world.objects[0].rgb = (0, 128, 128)
    SimCamera(world, camera).render()


def test_step_moves_objects_and_bounces_inside_the_workspace():
    world = load_world(WORLDS_DIR / "moving.yaml")
    start = {o.name: o.position_m.copy() for o in world.objects}
    world.step(0.1)
    for obj in world.objects:
        assert obj.position_m == pytest.approx(start[obj.name] + obj.velocity_m_s * 0.1)
    for _ in range(2000):
        world.step(0.02)
        for obj in world.objects:
            assert world.workspace.contains(obj.position_m, obj.radius_m - 1e-9)
    assert world.time_s == pytest.approx(40.1)


def test_held_objects_do_not_move_and_bad_dt_is_refused():
    world = load_world(WORLDS_DIR / "moving.yaml")
    obj = world.objects[0]
    obj.held = True
    before = obj.position_m.copy()
    world.step(1.0)
    assert np.array_equal(obj.position_m, before)
    with pytest.raises(WorldError, match="dt_s"):
        world.step(-0.1)
