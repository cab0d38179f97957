"""Antipodal grasps on trimesh meshes and the language target."""

import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from robossl_pvp.grasping import AntipodalPlanner, Grasp, with_pose_error


def standing_plate(radius=0.1, thickness=0.012):
    """A plate as it stands in a rack slot: its faces normal to the world y axis."""
    mesh = trimesh.creation.cylinder(radius=radius, height=thickness, sections=48)
    pose = trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0])
    pose[:3, 3] = [0.5, 0.0, 0.2]
    return mesh, pose


def test_plate_grasps_are_antipodal_from_above():
    mesh, pose = standing_plate()
    planner = AntipodalPlanner(num_samples=256)
    grasps = planner.grasps_on_mesh(mesh, pose, "blue plate", np.random.default_rng(0))
    assert len(grasps) > 10, "the faces of a standing plate near its rim are graspable"
    centre, radius = pose[:3, 3], 0.1
    for g in grasps:
        rot = g.pose[:3, :3]
        np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-9)
        assert np.linalg.det(rot) > 0
        np.testing.assert_allclose(rot[:, 2], [0, 0, -1], atol=1e-9)  # from above
        np.testing.assert_allclose(abs(rot[1, 0]), 1, atol=1e-9)  # closing across the faces
        assert g.width == pytest.approx(0.012, abs=1e-6)
        assert 0 <= g.depth <= planner.max_depth
        # the depth is the rim's height above the grip site
        dx, dz = g.pose[0, 3] - centre[0], g.pose[2, 3] - centre[2]
        assert g.depth == pytest.approx(math.sqrt(radius**2 - dx**2) - dz, abs=3e-3)
        assert g.score == pytest.approx(1.0)


def test_width_bounds_and_friction_cone():
    mesh, pose = standing_plate(thickness=0.09)
    assert AntipodalPlanner().grasps_on_mesh(mesh, pose, "p", np.random.default_rng(0)) == []
    # a prism on a wedge whose faces are 30 degrees apart: outside a cone of atan(0.2)
    # (11 deg), inside one of atan(1) (45 deg); the pads' fit is off, since flat pads on
    # faces 30 degrees apart rest on the wedge's edge
    angle = math.radians(30)
    corners = [[0, 0], [0.05, 0], [0.05 * math.cos(angle), 0.05 * math.sin(angle)]]
    wedge = trimesh.creation.extrude_triangulation(corners, [[0, 1, 2]], 0.05)
    rng = np.random.default_rng(0)
    assert (
        AntipodalPlanner(friction=0.2, min_pad_support=0).grasps_on_mesh(wedge, np.eye(4), "w", rng)
        == []
    )
    assert AntipodalPlanner(friction=1.0, min_pad_support=0).grasps_on_mesh(
        wedge, np.eye(4), "w", rng
    )


def test_flat_plate_has_no_grasp_from_above():
    """Lying flat, the faces' axis is vertical and the rim is wider than the gripper."""
    mesh, _ = standing_plate()
    grasps = AntipodalPlanner().grasps_on_mesh(mesh, np.eye(4), "p", np.random.default_rng(0))
    assert grasps == []


def test_zero_pose_error_keeps_the_grasps_and_draws_nothing():
    mesh, pose = standing_plate()
    grasps = AntipodalPlanner().grasps_on_mesh(mesh, pose, "p", np.random.default_rng(0))
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    assert with_pose_error(grasps, 0.0, 0.0, rng) == grasps
    assert rng.bit_generator.state == state  # the episode's other draws are unchanged


def test_pose_error_has_the_set_scale_in_the_grasp_frame():
    base = np.eye(4)
    base[:3, :3] = Rotation.from_euler("xyz", [30, -20, 70], degrees=True).as_matrix()
    base[:3, 3] = [0.5, 0.1, 0.2]
    grasp = Grasp(base, 0.012, 0.9, "p", 0.015)
    noisy = with_pose_error([grasp] * 4000, 0.003, 2.0, np.random.default_rng(1))
    errors = [np.linalg.inv(base) @ g.pose for g in noisy]
    shift = np.array([e[:3, 3] for e in errors])
    turn = np.degrees([Rotation.from_matrix(e[:3, :3]).as_rotvec() for e in errors])
    np.testing.assert_allclose(shift.std(0), 0.003, rtol=0.06)
    np.testing.assert_allclose(turn.std(0), 2.0, rtol=0.06)
    np.testing.assert_allclose(shift.mean(0), 0, atol=2e-4)
    assert all((g.width, g.depth, g.target) == (0.012, 0.015, "p") for g in noisy)
    # each grasp gets its own error, reproducibly from the generator
    assert len({g.pose[0, 3] for g in noisy}) == len(noisy)
    again = with_pose_error([grasp] * 3, 0.003, 2.0, np.random.default_rng(1))
    np.testing.assert_array_equal(again[2].pose, noisy[2].pose)


def _wall_grasp(angle: float, height: float = 0.075) -> np.ndarray:
    """A pinch of the cup's wall from above at ``angle`` about its axis, closing radially."""
    radial = np.array([math.cos(angle), math.sin(angle), 0.0])
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([radial, np.cross([0, 0, -1.0], radial), [0, 0, -1.0]])
    pose[:3, 3] = 0.0343 * radial + [0, 0, height]  # mid-wall at a face's centre
    return pose


def test_pad_support_keeps_a_face_and_rejects_a_corner_of_the_cup_wall():
    from robossl_pvp.entities import Cup

    mesh, planner = Cup("cup").mesh, AntipodalPlanner()
    corner = math.pi / 12  # the 12-sided wall's first corner, between two faces
    assert planner.pad_support(mesh, _wall_grasp(0.0), 0.005) == pytest.approx(1.0)
    assert planner.pad_support(mesh, _wall_grasp(corner), 0.005) < 0.3
    # a shallow pinch is tactile regrasping's case, not the planner's: support stays full
    assert planner.pad_support(mesh, _wall_grasp(0.0, height=0.088), 0.005) == pytest.approx(1.0)


def test_cup_grasps_all_rest_their_pads_on_the_wall():
    from robossl_pvp.entities import Cup

    mesh, planner = Cup("cup").mesh, AntipodalPlanner()
    rng = np.random.default_rng(0)
    kept = planner.grasps_on_mesh(mesh, np.eye(4), "cup", rng)
    everything = replace(planner, min_pad_support=0.0).grasps_on_mesh(
        mesh, np.eye(4), "cup", np.random.default_rng(0)
    )
    assert 0 < len(kept) < len(everything)
    # the filter drops exactly the unfiltered candidates whose pads rest on under half a face
    supported = [planner.pad_support(mesh, g.pose, g.width) >= 0.5 for g in everything]
    assert len(kept) == sum(supported)


# -- grasps from the scene camera's view ------------------------------------------------------
def test_palette_colours_are_named_by_hue_and_greys_by_brightness():
    from robossl_pvp.entities import COLOURS
    from robossl_pvp.perception import nearest_colour

    for name, rgba in COLOURS.items():
        for shade in (0.45, 0.8, 1.0):  # shading scales a colour, it keeps its hue
            rgb = np.asarray(rgba[:3]) * (shade if name != "black" else 1.0) * 255
            assert nearest_colour(rgb) == name, (name, shade)


@pytest.fixture(scope="module")
def rack():
    from robossl_pvp.tasks import make_dish_rack

    env = make_dish_rack(num_plates=3, image_size=64, random_state=0)
    env.reset()
    return env


def test_the_camera_sees_and_names_every_plate_and_grasps_land_on_its_rim(rack):
    """Detections carry the sensed colour; grasps planned on the point cloud alone sit on
    the plate's top rim, closing across its faces, each on the plate the camera saw."""
    from robossl_pvp.grasping import PointCloudPlanner
    from robossl_pvp.perception import detect

    task, physics = rack.task, rack.physics
    view = task.scene_rgbd(physics)
    seen = detect(view, {o.name: o.kind for o in task.objects})
    assert sorted(d.name for d in seen) == sorted(o.name for o in task.objects)
    for d in seen:
        assert d.name == d.segment  # the sensed colour names it as the scene does
        truth = task.object_pose(physics, d.segment)[:3, 3]
        assert np.linalg.norm(d.top[[1]] - truth[[1]]) < 0.02  # in its slot (y)
    grasps = PointCloudPlanner().plan(task, physics, "plates", 0)
    assert len({g.segment for g in grasps}) == 3
    for g in grasps:
        plate = task.object_pose(physics, g.segment)
        axis = plate[:3, 2]  # the plate's own axis: the fingers close across its faces
        assert abs(g.pose[:3, 0] @ axis) > 0.95
        np.testing.assert_allclose(g.pose[:3, 2], [0, 0, -1], atol=1e-9)
        assert abs(g.pose[1, 3] - plate[1, 3]) < 0.01  # within its slot
        assert 0.002 < g.width < 0.02  # 10-14 mm thick, thinner on the chamfered rim
        assert 0 <= g.depth <= 0.03


def test_a_target_the_camera_does_not_see_is_refused_and_counts_as_no_grasp(rack):
    from robossl.errors import ConfigError
    from robossl_pvp.collection import CollectionConfig, Collector
    from robossl_pvp.grasping import PointCloudPlanner

    task, physics = rack.task, rack.physics
    absent = next(
        c for c in ("orange", "black", "yellow", "purple") if f"{c} plate" not in task.object_names
    )
    with pytest.raises(ConfigError, match="no object in the scene answers"):
        PointCloudPlanner().plan(task, physics, f"{absent} plate", 0)
    collector = Collector(rack, CollectionConfig(planner="point_cloud", target=f"{absent} plate"))
    assert collector._plan(np.random.default_rng(0), 0) == []
