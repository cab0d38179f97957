"""View adjustment in the real studio: oracle matches with outliers bring the camera to the
reference's pose, and the loop stops once the keypoint distance stops improving."""

import cv2
import numpy as np
import pytest

from robossl_photobot.adjust import adjust_view
from robossl_photobot.camera import pose_error, project
from robossl_photobot.matchers import OracleMatcher, transfer_points
from robossl_photobot.studio import make_studio


@pytest.mark.slow
def test_adjustment_reaches_the_reference_pose_with_outliers():
    env = make_studio(image_size=96, random_state=0, scene="mug_and_book", ik_samples=16)
    env.reset()
    task, physics = env.task, env.physics
    K = task.intrinsics()
    home = task.camera_pose(physics)
    goal = home.copy()
    goal[:3, :3] = home[:3, :3] @ cv2.Rodrigues(np.array([0.03, -0.05, 0.0]))[0]
    goal[:3, 3] += [0.04, -0.05, 0.03]
    assert task.move_camera(physics, goal).reached
    reference = task.view(physics)
    task.move_camera(physics, home)
    rows, cols = np.mgrid[2:96:4, 2:96:4]
    grid = np.stack([cols.ravel(), rows.ravel()], 1).astype(np.float64)

    def truth(padded_reference, image):
        now = task.view(physics)
        where = transfer_points(
            grid, reference.depth, reference.T_world_camera, now.depth, now.T_world_camera, K
        )
        known = np.isfinite(where).all(1)
        return grid[known], where[known]

    keypoints = np.stack(list(task.keypoints(physics).values()))
    target, _ = project(keypoints, K, reference.T_world_camera)

    def keypoint_error(view, padded):
        now, _ = project(keypoints, K, view.T_world_camera)
        return float(np.linalg.norm(padded.to_padded(target) - now, axis=1).mean())

    matcher = OracleMatcher(truth, outlier_rate=0.3, random_state=0)
    result = adjust_view(
        task,
        physics,
        reference.rgb,
        matcher,
        ("magsac", 50.0),
        k=40,
        max_steps=5,
        truth=keypoint_error,
    )
    errors = result.errors_px
    assert errors[0] > 5 and min(errors) < 0.5, errors
    final = result.steps[result.best].view.T_world_camera
    metres, degrees = pose_error(final, reference.T_world_camera)
    assert metres < 0.005 and degrees < 0.5
    assert len(result.steps) < 6  # stopped by patience before max_steps
    assert result.photo.shape == (96, 96, 3)
