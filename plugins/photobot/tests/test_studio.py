"""The studio against MuJoCo's own ground truth: depth, segmentation, keypoints, camera moves."""

import mujoco
import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl_photobot import camera as cam
from robossl_photobot.studio import SCENE_CENTRE, make_studio


@pytest.fixture(scope="module")
def studio():
    env = make_studio(
        image_size=96, width=128, random_state=3, scene="human_and_cellphone", emotion="surprised"
    )
    yield env.task, env.physics  # env.physics is a weak proxy: the fixture keeps env alive


def test_depth_back_projection_lands_on_the_rendered_surface(studio):
    task, physics = studio
    view = task.view(physics)
    K, T = task.intrinsics(), view.T_world_camera
    rng = np.random.default_rng(0)
    pixels = np.c_[rng.integers(0, 128, 60), rng.integers(0, 96, 60)].astype(float)
    world = cam.back_project(pixels, cam.sample_depth(view.depth, pixels), K, T)
    origin = T[:3, 3]
    geom = np.zeros(1, np.int32)
    for point, (u, v) in zip(world, pixels.astype(int), strict=True):
        direction = (point - origin) / np.linalg.norm(point - origin)
        distance = mujoco.mj_ray(
            physics.model.ptr, physics.data.ptr, origin, direction, None, 1, -1, geom
        )
        # the ray MuJoCo casts through the back-projected point hits a surface there ...
        assert distance == pytest.approx(np.linalg.norm(point - origin), abs=3e-3)
        # ... and it is the geom the segmentation shows at that pixel
        assert task._segment_of_geom[geom[0]] == view.segmentation[v, u]


def test_projected_keypoints_fall_on_their_objects_segment(studio):
    task, physics = studio
    view = task.view(physics)
    points = task.keypoints(physics)
    assert {"person/head", "person/left_hand", "person/right_hand", "cellphone_0"} <= set(points)
    uv, z = cam.project(np.stack(list(points.values())), task.intrinsics(), view.T_world_camera)
    matched = 0
    for name, (u, v), depth in zip(points, uv, z, strict=True):
        category = "person" if name.startswith("person/") else name.rsplit("_", 1)[0]
        pixel = int(round(v)), int(round(u))
        assert 0 <= pixel[0] < 96 and 0 <= pixel[1] < 128, name
        occluded = view.depth[pixel] < depth - 0.12  # something well in front of it
        matched += view.names[int(view.segmentation[pixel])] == category
        assert occluded or view.names[int(view.segmentation[pixel])] == category, name
    assert matched >= 3


def test_move_camera_reaches_a_reachable_pose_to_a_millimetre(studio):
    task, physics = studio
    assert task.calibration.residual_m < 1e-6
    target = cam.look_at([0.45, 0.15, 1.05], SCENE_CENTRE)
    move = task.move_camera(physics, target)
    assert move.reached, move.message
    assert move.error_m < 1e-3 and move.error_deg < 0.5
    error_m, error_deg = cam.pose_error(task.view(physics).T_world_camera, target)
    assert error_m < 1e-3 and error_deg < 0.5


def test_an_unreachable_pose_leaves_the_camera_where_it_was_and_says_so(studio):
    """Section 6.4.2: a pose outside the workspace, and the robot does not move."""
    task, physics = studio
    task.initialize_episode(physics, None)
    before = task.camera_pose(physics)
    move = task.move_camera(physics, cam.look_at([2.0, 0.0, 1.3], SCENE_CENTRE))
    assert not move.reached
    assert "the camera did not move" in move.message
    assert np.allclose(move.T_world_camera, before) and move.error_m > 0.5
    assert np.allclose(task.camera_pose(physics), before)


def test_asked_for_it_an_unreachable_pose_gets_the_closest_reachable_one(studio):
    task, physics = studio
    target = cam.look_at([2.0, 0.0, 1.3], SCENE_CENTRE)
    move = task.move_camera(physics, target, closest_if_unreached=True)
    assert not move.reached
    assert "out of the arm's reach" in move.message
    assert move.error_m > 0.5
    assert np.allclose(move.T_world_camera, task.camera_pose(physics))
    assert np.linalg.norm(move.T_world_camera[:3, 3] - [0, 0, 0.6]) < 1.3  # within the arm's span


def test_varied_seeds_differ_in_room_table_and_lighting_not_in_their_subject():
    """With ``vary`` two seeds of a preset share its objects, not the room's geometry."""
    a, b = (
        make_studio(image_size=32, random_state=s, scene="mug_and_book", vary=True) for s in (1, 2)
    )
    va, vb = a.task.variation, b.task.variation
    assert va.half_extent != vb.half_extent and va.table_offset != vb.table_offset
    assert va.light_gain != vb.light_gain
    keys = lambda env: sorted(p.key for p in env.task.subject_parts().values())  # noqa: E731
    assert {"book_0", "mug_0"} <= set(keys(a)) and {"book_0", "mug_0"} <= set(keys(b))
    fixed = make_studio(image_size=32, random_state=1, scene="mug_and_book").task.variation
    assert fixed.half_extent == (2.2, 1.8) and fixed.clutter == ()


@pytest.mark.slow
def test_same_seed_same_scene_other_seed_another():
    views, infos = [], []
    for seed in (11, 11, 12):
        env = make_studio(image_size=64, random_state=seed)
        infos.append(env.task.scene_info())
        views.append(env.task.view(env.physics).rgb)
    assert infos[0] == infos[1] and np.array_equal(views[0], views[1])
    assert not np.array_equal(views[0], views[2])


def test_steps_hold_the_commanded_configuration(studio):
    task, physics = studio
    q = task.arm.qpos(physics)
    for _ in range(3):
        task.before_step(physics, q, None)
        physics.step()
        task.after_substep(physics, None)
    assert np.allclose(task.arm.qpos(physics), q)


@pytest.mark.parametrize("kwargs", [{"image_size": 0}, {"scene": "kitchen"}, {"fovy": 200.0}])
def test_bad_arguments_are_refused(kwargs):
    with pytest.raises(ConfigError):
        make_studio(**kwargs)
