"""The PvP simulators: scene, task API, impedance control, tactile sensing, failure physics.

One dish-rack environment is shared (building one compiles the Panda's 58 meshes); every
test that moves it starts from a seeded reset, so the plates are the same each time.
"""

import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl_pvp.control import COMPLIANT, ROTATION_COMPLIANT, STIFF, Stiffness, pose_error
from robossl_pvp.tasks import PadContact, make_dish_rack, make_table_setting

PLATE = "green plate"


@pytest.fixture(scope="module")
def env():
    return make_dish_rack(
        num_plates=3, image_size=64, random_state=0, colours=("red", "green", "blue")
    )


def reset(env, seed=0):
    env.random_state.seed(seed)
    env.reset()
    return env.task, env.physics


def grasp_pose(task, physics, name, depth, offset=0.0):
    """A pinch of the plate's top rim ``depth`` deep, fingers closing along its axis."""
    plate = task.object_pose(physics, name)
    radius = next(o for o in task._targets if o.name == name).radius
    pose = np.eye(4)
    x = plate[:3, 2] * np.sign(plate[1, 2])
    z = plate[:3, 1]  # the plate's in-plane "down": the approach axis
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = plate[:3, 3] - (radius - depth) * z + [0, offset, 0]
    return pose


def grasp(task, physics, name, depth, stiffness, offset=0.0):
    """Pregrasp, descend (stiff, open), close under ``stiffness``; the plate's pose before."""
    target = grasp_pose(task, physics, name, depth, offset)
    above = target.copy()
    above[2, 3] += 0.08
    task.servo(physics, above, 0, STIFF, duration=0.8, hold=0.2)
    task.servo(physics, target, 0, STIFF, duration=0.6, hold=0.3)
    before = task.object_pose(physics, name)
    task.servo(physics, target, 1, stiffness, duration=0.6)
    return before


def test_dish_rack_scene_and_observables(env):
    task, physics = reset(env)
    step = env.step(np.zeros(7))
    obs = step.observation
    assert obs["wrist_rgb"].shape == (64, 64, 3) and obs["wrist_rgb"].dtype == np.uint8
    assert obs["arm_qpos"].shape == (7,) and obs["object_poses"].shape == (3, 7)
    assert [o.name for o in task.objects] == ["red plate", "green plate", "blue plate"]
    assert all(task.object_in_goal(physics, o.name) for o in task.objects)
    assert step.reward == 1.0
    mesh = task.objects[1].mesh
    assert mesh.is_watertight and mesh.extents[2] < 0.02 < mesh.extents[0]
    assert task.ee_pose(physics).shape == (4, 4) and task.arm_qpos(physics).shape == (7,)


@pytest.mark.slow
def test_episodes_vary_plates_from_the_random_state():
    env = make_dish_rack(num_plates=2, image_size=16, random_state=3)
    env.reset()
    first = [(o.name, o.mesh.extents[0]) for o in env.task.objects]
    env.reset()
    second = [(o.name, o.mesh.extents[0]) for o in env.task.objects]
    assert first != second
    env.random_state.seed(3)
    env.reset()
    assert [(o.name, o.mesh.extents[0]) for o in env.task.objects] == first


def test_relative_action_moves_the_end_effector(env):
    task, physics = reset(env)
    start = task.ee_pose(physics)
    for _ in range(3):
        env.step([0.0, 0.0, 0.02, 0.0, 0.0, 0.1, 0.0])
    env.step(np.zeros(7))  # actions chain on the commanded pose: the arm catches up
    moved = np.linalg.inv(start) @ task.ee_pose(physics)
    assert moved[2, 3] == pytest.approx(0.06, abs=0.002)  # along the ee's own z
    assert np.arctan2(moved[1, 0], moved[0, 0]) == pytest.approx(0.3, abs=0.02)


def test_fast_reversed_retrieval_steps_are_played_in_full(env):
    # The fastest 5 Hz steps of a reversed retrieval move 6-8 cm (the 30 cm leg to the
    # clearance pose takes 1.2 s) and the arm lags them by over 2 cm. A 5 cm action bound and
    # a 2 cm chain limit lost 1.7-4.1 cm of such a place, and the plate met the rack.
    task, physics = reset(env)
    start = task.ee_pose(physics)
    steps = [0.02, 0.06, 0.08, 0.06, 0.02]
    for step in steps:
        env.step([0.0, 0.0, -step, 0.0, 0.0, 0.0, 0.0])
    env.step(np.zeros(7))
    moved = np.linalg.inv(start) @ task.ee_pose(physics)
    assert moved[2, 3] == pytest.approx(-sum(steps), abs=0.003)


def test_impedance_controller_tracks_a_pose(env):
    task, physics = reset(env)
    target = task.ee_pose(physics)
    target[:3, 3] += [0.08, 0.06, -0.1]
    c, s = np.cos(0.3), np.sin(0.3)
    target[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ target[:3, :3]
    samples = task.servo(physics, target, 0, STIFF, duration=0.8, hold=0.4, record_hz=120)
    error = pose_error(target, task.ee_pose(physics))
    assert np.linalg.norm(error[:3]) < 1e-3 and np.rad2deg(np.linalg.norm(error[3:])) < 1.0
    assert len(samples) == 145 and samples[1][0] == pytest.approx(1 / 120, abs=0.002)


@pytest.mark.slow
def test_lower_stiffness_gives_proportionally_larger_error_under_force(env):
    errors = []
    for kp in (800.0, 200.0):
        task, physics = reset(env)
        hand = physics.model.site_bodyid[task.panda.grip_site_id]
        physics.data.xfrc_applied[hand, :3] = [0.0, 6.0, 0.0]
        target = task.ee_pose(physics)
        task.servo(physics, target, 0, Stiffness(translational=kp), duration=0.1, hold=1.5)
        errors.append(np.linalg.norm(pose_error(target, task.ee_pose(physics))[:3]))
        physics.data.xfrc_applied[:] = 0
    assert errors[1] / errors[0] == pytest.approx(4.0, rel=0.15)


@pytest.mark.slow
def test_deep_grasp_has_a_larger_contact_area_than_a_shallow_one(env):
    areas = {}
    for depth in (0.018, 0.003):
        task, physics = reset(env)
        grasp(task, physics, PLATE, depth, STIFF)
        reading = task.tactile(physics)
        areas[depth] = reading.contact_area
        assert reading.images.shape == (2, 16, 16)
    print(f"contact area deep {areas[0.018] * 1e6:.1f} mm2, shallow {areas[0.003] * 1e6:.1f} mm2")
    assert areas[0.018] > 50e-6 and areas[0.003] < 0.3 * areas[0.018]


@pytest.mark.slow
def test_shallow_grasp_slips_out_during_a_fast_retrieval(env):
    slip = {}
    for depth in (0.018, 0.003):
        task, physics = reset(env)
        grasp(task, physics, PLATE, depth, STIFF)
        held = np.linalg.inv(task.ee_pose(physics)) @ task.object_pose(physics, PLATE)
        lifted = task.ee_pose(physics)
        lifted[2, 3] += 0.15
        task.servo(physics, lifted, 1, ROTATION_COMPLIANT, duration=0.5, hold=0.2)
        after = np.linalg.inv(task.ee_pose(physics)) @ task.object_pose(physics, PLATE)
        slip[depth] = np.linalg.norm(after[:3, 3] - held[:3, 3])
    print(f"slip in the hand: deep {slip[0.018] * 1e3:.1f} mm, shallow {slip[0.003] * 1e3:.1f} mm")
    assert slip[0.018] < 0.015 and slip[0.003] > 0.05


@pytest.mark.slow
def test_held_plate_does_not_turn_in_the_hand_while_held_still(env):
    # Under the pyramidal cone with the objects' own torsional friction (0.005) a held plate
    # crept about the pads' axis at ~4 deg/s and PvP episodes ended misplaced; the pads'
    # contact pairs (PadContact) hold it.
    turned = {}
    for name, contact in (("objects' own", PadContact(torsional=0.005)), ("pads'", None)):
        if contact is not None:
            env.task.pad_contact = contact  # the next compile reads it
        try:
            task, physics = reset(env)
            grasp(task, physics, PLATE, 0.018, COMPLIANT)
            lifted = task.ee_pose(physics)
            lifted[2, 3] += 0.15
            task.servo(physics, lifted, 1, ROTATION_COMPLIANT, duration=1.2)
            held = np.linalg.inv(task.ee_pose(physics)) @ task.object_pose(physics, PLATE)
            task.servo(physics, task.ee_pose(physics), 1, ROTATION_COMPLIANT, duration=1.0)
            after = np.linalg.inv(task.ee_pose(physics)) @ task.object_pose(physics, PLATE)
        finally:
            vars(env.task).pop("pad_contact", None)
        cos = (np.trace(held[:3, :3].T @ after[:3, :3]) - 1) / 2
        turned[name] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    print(f"in-hand turn in 1 s: {turned}")
    assert turned["objects' own"] > 3.0 and turned["pads'"] < 1.5


@pytest.mark.slow
def test_tactile_reads_a_lifted_plate_at_every_step(env):
    # physics.step() ends with the contacts of the new positions but the forces of the last
    # solve; when the pad contacts changed between two steps, the old forces read 0 N on a
    # pad that held the plate (6 of these 500 steps), and the cycle's checks saw a drop.
    task, physics = reset(env)
    before = grasp(task, physics, PLATE, 0.02, COMPLIANT)
    lifted = task.ee_pose(physics)
    lifted[2, 3] += 0.1
    task._set_reference(physics, lifted, 1.0)
    weakest = []
    for _ in range(500):
        task._track(physics, ROTATION_COMPLIANT)
        physics.step()
        weakest.append(task.tactile(physics).forces.min())
    assert task.object_pose(physics, PLATE)[2, 3] - before[2, 3] > 0.09  # lifted, held
    assert min(weakest) > 10.0, f"{sum(f < 1 for f in weakest)} steps read a pad below 1 N"


@pytest.mark.slow
def test_stiff_grasp_of_an_offset_plate_moves_it_in_the_rack(env):
    """Closing on a plate 12 mm off the fingers' centre: a stiff arm pushes it along, CCG yields.

    Measured (the plate's displacement from before the close to after the release) for
    episode seeds 0-4, grasp offsets -12, -8, -4, +4 and +8 mm and translational gains 15
    (CCG), 100, 300 and 900 (STIFF), under MuJoCo 4.0.1 and 4.2.0. What moves the numbers is
    the MuJoCo release (``mujoco>=3.2`` is not pinned, so a fresh install takes the newest):
    OpenBLAS kernels (OPENBLAS_CORETYPE Haswell, Sandybridge, Prescott), 2 threads instead of
    1 and offset changes of 1e-11 to 1e-8 m changed no digit. At -12 mm, over all five
    seeds and both releases, STIFF moved the plate 8.3-13.5 mm and CCG 0.28-2.0 mm (seed 0:
    9.4 mm stiff; CCG 0.28 mm on 4.2.0, 1.29 mm on 4.0.1), so 5 mm and 3 mm leave at least
    1.5x on each side; the test fails with CCG closing as stiffly (9.4 mm) or STIFF as
    compliantly (0.28 mm). The -8 mm grasp used before separated the two only for seed 0
    on MuJoCo 4.0.1 (6.7 vs 0.03 mm); on 4.2.0 it gives 1.8 vs 0.17 mm, and seeds 1-4
    stay under 1 mm both ways on either release: a stiff arm there hardly preloads the plate.
    """
    moved = {}
    for name, stiffness in (("stiff", STIFF), ("compliant", COMPLIANT)):
        task, physics = reset(env)
        before = grasp(task, physics, PLATE, 0.018, stiffness, offset=-0.012)
        task.servo(physics, task.ee_pose(physics), 0, stiffness, duration=0.5)
        moved[name] = np.linalg.norm(task.object_pose(physics, PLATE)[:3, 3] - before[:3, 3])
    print(
        f"plate moved after release: stiff {moved['stiff'] * 1e3:.2f} mm, "
        f"compliant {moved['compliant'] * 1e3:.2f} mm"
    )
    assert moved["stiff"] > 5e-3 and moved["compliant"] < 3e-3


def test_scene_rgbd_segments_every_plate(env):
    task, physics = reset(env)
    view = task.scene_rgbd(physics, height=96, width=128)
    assert view.rgb.shape == (96, 128, 3) and view.depth.shape == (96, 128)
    for obj in task.objects:
        mask = view.masks[obj.name]
        assert mask.sum() > 20
        centre = np.linalg.inv(view.T_world_camera) @ np.append(obj.goal_pose[:3, 3], 1)
        u, v, _ = view.K @ (centre[:3] / centre[2])
        rows, cols = np.nonzero(mask)
        assert rows.min() - 3 <= v <= rows.max() + 3 and cols.min() - 3 <= u <= cols.max() + 3


def test_in_collision_checks_and_restores_the_state(env):
    task, physics = reset(env)
    state = physics.get_state().copy()
    q = task.arm_qpos(physics)
    assert not task.panda.in_collision(physics, q)
    down = q.copy()
    down[1] += 0.8  # shoulder forward: the hand in the rack and on the table
    assert task.panda.in_collision(physics, down)
    np.testing.assert_array_equal(physics.get_state(), state)


def test_table_setting_starts_with_bowl_and_cup_in_their_goals():
    env = make_table_setting(image_size=32, random_state=1)
    env.reset()
    task, physics = env.task, env.physics
    assert sorted(o.kind for o in task.objects) == ["bowl", "cup"]
    assert all(task.object_in_goal(physics, o.name) for o in task.objects)
    view = task.scene_rgbd(physics, height=48, width=64)
    assert set(view.masks) == set(task.object_names) and len(task.object_names) == 4


@pytest.mark.slow
def test_thin_cup_wall_is_gripped_with_the_hands_full_force():
    # The finger gain saturated the 20 N limit only for objects thicker than ~10 mm; the
    # cup's 5 mm wall was squeezed with 11 N, the bowl's 6 mm with 13 N, and bowls fell.
    env = make_table_setting(image_size=32, random_state=1)
    env.reset()
    task, physics = env.task, env.physics
    cup = next(o for o in task.objects if o.kind == "cup")
    pose = task.object_pose(physics, cup.name)
    grip = np.eye(4)
    grip[:3, :3] = pose[:3, :3] @ np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])
    grip[:3, 3] = pose[:3, :3] @ [0.0343, 0.0, 0.075] + pose[:3, 3]  # mid-wall, a face centre
    above = grip.copy()
    above[2, 3] += 0.08
    task.servo(physics, above, 0, STIFF, duration=0.8, hold=0.2)
    task.servo(physics, grip, 0, STIFF, duration=0.6, hold=0.3)
    task.servo(physics, grip, 1, COMPLIANT, duration=0.6)
    reading = task.tactile(physics)
    assert reading.coverage > 0.9  # the pads lie flat on the wall's face
    assert reading.forces.min() > 18.0


def test_bad_input_is_one_clear_error(env):
    task, physics = reset(env)
    with pytest.raises(ConfigError, match="red plate"):
        task.object_pose(physics, "gren plate")
    with pytest.raises(ConfigError, match="colours"):
        task.resolve_target("pink plate")
    assert task.resolve_target("plates") == task.object_names
    assert task.resolve_target("blue plate") == ["blue plate"]
    with pytest.raises(ConfigError, match="valid"):
        make_dish_rack(num_plates=2, colours=("red", "mauve"))
    with pytest.raises(ConfigError, match="reach"):
        make_dish_rack(num_plates=2, num_slots=16)
    with pytest.raises(ConfigError, match="num_slots"):
        make_dish_rack(num_plates=4, num_slots=3)
    with pytest.raises(ConfigError, match="num_plates"):
        make_dish_rack(num_plates=0)
    with pytest.raises(ValueError, match="translational"):
        Stiffness(translational=-1.0)


def test_targets_are_checked_against_what_any_episode_can_name():
    rack = make_dish_rack(num_plates=2, image_size=32).task
    for target in ("plates", "plate", "objects", "blue plate", "red", "green plates"):
        rack.check_target(target)
    with pytest.raises(ConfigError, match="'mug'"):
        rack.check_target("mug")
    fixed = make_dish_rack(num_plates=2, image_size=32, colours=("blue", "red")).task
    fixed.check_target("red plate")
    with pytest.raises(ConfigError, match="'green plate'"):
        fixed.check_target("green plate")
    table = make_table_setting(image_size=32).task
    table.check_target("bowl")
    table.check_target("blue cup")
    with pytest.raises(ConfigError, match="'coaster'"):
        table.check_target("coaster")  # a support, never picked
