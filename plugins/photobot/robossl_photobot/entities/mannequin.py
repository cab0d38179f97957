"""A posable seated mannequin: the "person" of the studio's photos.

The dissertation's users posed for three emotion categories (confident, happy, surprised,
section 6.4.1). The mannequin has the joints those poses need: torso pitch and twist, a
three-axis neck, and per arm a three-axis shoulder and an elbow. Each emotion has named
pose archetypes (:data:`ARCHETYPES`, e.g. confident: hands on hips or arms crossed), and
continuous pose parameters (:data:`PARAMETERS`: head turn, nod, tilt, lean, twist, arm raise,
elbow bend) offset an archetype, so a gallery holds many distinct poses of each category and
a user's pose can resemble a reference more or less (the situation Fig 6.8 studies). The face
(eyes, nose, mouth shaped by the emotion) gives the head a visible front.

Local frame: the mannequin faces +x, its left is +y, the floor is ``z = 0``. It sits on a
stool (a separate entity, so segmentation can tell them apart).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from dm_control import mjcf

from robossl_photobot.entities.appearance import SKIN_TONES, add_material, colour
from robossl_photobot.entities.base import StaticEntity, add_scene_geom

__all__ = ["ARCHETYPES", "EMOTIONS", "PARAMETERS", "Mannequin", "Stool", "pose_angles"]

EMOTIONS = ("confident", "happy", "surprised")

_SIDES = ("left", "right")
_ARM_JOINTS = ("shoulder_pitch", "shoulder_abduct", "shoulder_twist", "elbow")
JOINTS = ("torso_pitch", "torso_twist", "head_yaw", "head_pitch", "head_roll") + tuple(
    f"{side}_{joint}" for side in _SIDES for joint in _ARM_JOINTS
)

#: Emotion -> archetype name -> joint angles in degrees (joints not named are 0). Arm angles
#: are given for both sides with ``arm_*`` (mirrored) or per side with ``left_*``/``right_*``.
#: Signs: pitch +forward, abduct +outward, elbow +flexed, head_pitch +down, head_roll +left.
ARCHETYPES: dict[str, dict[str, dict[str, float]]] = {
    "confident": {
        "hands_on_hips": {
            "arm_shoulder_pitch": -41,
            "arm_shoulder_abduct": -42,
            "arm_shoulder_twist": 43,
            "arm_elbow": 111,
            "head_pitch": -8,
            "torso_pitch": -5,
        },
        "arms_crossed": {
            "arm_shoulder_pitch": 29,
            "arm_shoulder_abduct": 5,
            "arm_shoulder_twist": -68,
            "arm_elbow": 105,
            "head_pitch": -5,
        },
    },
    "happy": {
        "arms_up": {"arm_shoulder_abduct": 145, "arm_elbow": 15, "head_roll": 8, "head_pitch": -6},
        "wave": {
            "right_shoulder_abduct": 170,
            "right_shoulder_twist": -91,
            "right_elbow": 79,
            "left_shoulder_abduct": 8,
            "head_roll": -10,
            "torso_twist": 8,
        },
    },
    "surprised": {
        "hands_to_cheeks": {
            "arm_shoulder_pitch": 73,
            "arm_shoulder_twist": -27,
            "arm_elbow": 136,
            "head_pitch": -10,
        },
        "hands_up": {
            "arm_shoulder_pitch": 91,
            "arm_shoulder_abduct": 72,
            "arm_shoulder_twist": -34,
            "arm_elbow": 87,
            "torso_pitch": -10,
            "head_pitch": -6,
        },
    },
}

#: Continuous pose parameters (degrees) and the ranges the studio samples them from.
PARAMETERS: dict[str, tuple[float, float]] = {
    "head_yaw": (-25.0, 25.0),
    "head_pitch": (-10.0, 10.0),
    "head_roll": (-10.0, 10.0),
    "torso_pitch": (-8.0, 8.0),
    "torso_twist": (-15.0, 15.0),
    "arm_raise": (-12.0, 12.0),
    "elbow_bend": (-15.0, 15.0),
}


def pose_angles(emotion: str, archetype: str, parameters: Mapping[str, float]) -> dict[str, float]:
    """Joint angles (radians, :data:`JOINTS`) of an archetype offset by continuous parameters.

    ``arm_raise`` adds to both shoulders' abduction and ``elbow_bend`` to both elbows; the
    other parameters add to the joint of their name.
    """
    spec = ARCHETYPES[emotion][archetype]
    degrees = dict.fromkeys(JOINTS, 0.0)
    for key, value in spec.items():
        if key.startswith("arm_"):
            for side in _SIDES:
                degrees[f"{side}_{key[4:]}"] += value
        else:
            degrees[key] += value
    for key, value in parameters.items():
        if key == "arm_raise":
            for side in _SIDES:
                degrees[f"{side}_shoulder_abduct"] += value
        elif key == "elbow_bend":
            for side in _SIDES:
                degrees[f"{side}_elbow"] += value
        else:
            degrees[key] += value
    return {key: float(np.deg2rad(value)) for key, value in degrees.items()}


class Mannequin(StaticEntity):
    """The articulated person (hinge joints posed kinematically by :meth:`set_pose`).

    Args:
        random_state: draws skin tone, clothes and hair.
        emotion: shapes the mouth (a smile, an open "O", a straight line).

    Attributes:
        sites: keypoint sites ``{"head", "left_hand", "right_hand"}``.
    """

    category = "person"

    def _build(self, random_state: np.random.RandomState, emotion: str = "confident"):
        rs = random_state
        root = self._mjcf_root = mjcf.RootElement(model="mannequin")
        skin = root.asset.add(
            "material",
            name="skin",
            specular=0.1,
            rgba=[*SKIN_TONES[rs.randint(len(SKIN_TONES))], 1],
        )
        shirt = add_material(root, "shirt", colour(rs)[1], rs)
        trousers = add_material(
            root, "trousers", colour(rs, ["blue", "black", "grey", "brown"])[1], rs
        )
        hair = root.asset.add(
            "material", name="hair", rgba=[*colour(rs, ["black", "brown", "yellow", "grey"])[1], 1]
        )
        dark = root.asset.add("material", name="dark", rgba=[0.05, 0.04, 0.04, 1])
        lips = root.asset.add("material", name="lips", rgba=[0.55, 0.15, 0.15, 1])
        self.joints: dict[str, object] = {}

        pelvis = root.worldbody.add("body", name="pelvis", pos=[0, 0, 0.52])
        add_scene_geom(pelvis, type="ellipsoid", size=[0.12, 0.17, 0.08], material=trousers)
        for y in (0.095, -0.095):
            add_scene_geom(
                pelvis,
                type="capsule",
                fromto=[0, y, 0, 0.42, y, 0],
                size=[0.065],
                material=trousers,
            )
            add_scene_geom(
                pelvis,
                type="capsule",
                fromto=[0.42, y, 0, 0.45, y, -0.44],
                size=[0.05],
                material=trousers,
            )
            add_scene_geom(
                pelvis, type="box", size=[0.12, 0.05, 0.03], pos=[0.5, y, -0.49], material=dark
            )

        torso = pelvis.add("body", name="torso", pos=[0, 0, 0.06])
        self._hinge(torso, "torso_pitch", [0, 1, 0])
        self._hinge(torso, "torso_twist", [0, 0, 1])
        add_scene_geom(
            torso, type="ellipsoid", size=[0.11, 0.18, 0.25], pos=[0, 0, 0.23], material=shirt
        )

        neck = torso.add("body", name="neck", pos=[0, 0, 0.47])
        self._hinge(neck, "head_yaw", [0, 0, 1])
        self._hinge(neck, "head_pitch", [0, 1, 0])
        self._hinge(neck, "head_roll", [1, 0, 0])
        add_scene_geom(
            neck, type="capsule", fromto=[0, 0, -0.02, 0, 0, 0.07], size=[0.045], material=skin
        )
        add_scene_geom(
            neck, type="ellipsoid", size=[0.1, 0.085, 0.115], pos=[0, 0, 0.16], material=skin
        )
        add_scene_geom(
            neck, type="ellipsoid", size=[0.095, 0.088, 0.07], pos=[-0.015, 0, 0.21], material=hair
        )
        for y in (0.035, -0.035):
            add_scene_geom(neck, type="sphere", size=[0.012], pos=[0.086, y, 0.18], material=dark)
        add_scene_geom(
            neck, type="ellipsoid", size=[0.02, 0.012, 0.02], pos=[0.1, 0, 0.15], material=skin
        )
        mouth = {
            "happy": [0.012, 0.036, 0.012],
            "surprised": [0.012, 0.018, 0.02],
            "confident": [0.008, 0.028, 0.004],
        }[emotion]
        add_scene_geom(neck, type="ellipsoid", size=mouth, pos=[0.088, 0, 0.105], material=lips)
        self.sites = {
            "head": neck.add("site", name="head", pos=[0, 0, 0.16], size=[0.01], rgba=[0, 0, 0, 0])
        }

        for side, sign in (("left", 1.0), ("right", -1.0)):
            shoulder = torso.add("body", name=f"{side}_shoulder", pos=[0, sign * 0.2, 0.41])
            # pitch about -y raises the arm forward; abduction about +-x swings it outward
            self._hinge(shoulder, f"{side}_shoulder_pitch", [0, -1, 0])
            self._hinge(shoulder, f"{side}_shoulder_abduct", [sign, 0, 0])
            self._hinge(shoulder, f"{side}_shoulder_twist", [0, 0, sign])
            add_scene_geom(
                shoulder,
                type="capsule",
                fromto=[0, 0, 0, 0, 0, -0.27],
                size=[0.045],
                material=shirt,
            )
            elbow = shoulder.add("body", name=f"{side}_elbow", pos=[0, 0, -0.27])
            self._hinge(elbow, f"{side}_elbow", [0, -1, 0])
            add_scene_geom(
                elbow, type="capsule", fromto=[0, 0, 0, 0, 0, -0.24], size=[0.036], material=skin
            )
            add_scene_geom(
                elbow, type="ellipsoid", size=[0.03, 0.045, 0.055], pos=[0, 0, -0.3], material=skin
            )
            self.sites[f"{side}_hand"] = elbow.add(
                "site", name=f"{side}_hand", pos=[0, 0, -0.3], size=[0.01], rgba=[0, 0, 0, 0]
            )

    def _hinge(self, body, name: str, axis) -> None:
        self.joints[name] = body.add("joint", name=name, type="hinge", axis=axis, damping=1.0)

    def set_pose(self, physics, angles: Mapping[str, float]) -> None:
        """Set the joints named in ``angles`` (radians), the others to 0; at rest."""
        joints = [self.joints[name] for name in JOINTS]
        physics.bind(joints).qpos = [angles.get(name, 0.0) for name in JOINTS]
        physics.bind(joints).qvel = 0.0


class Stool(StaticEntity):
    """The seat the mannequin sits on."""

    category = "chair"

    def _build(self, random_state: np.random.RandomState, seat_z: float = 0.44):
        self._mjcf_root = mjcf.RootElement(model="stool")
        paint = add_material(self._mjcf_root, "stool", colour(random_state)[1], random_state)
        body = self._mjcf_root.worldbody
        add_scene_geom(
            body, type="cylinder", size=[0.2, 0.02], pos=[0, 0, seat_z - 0.02], material=paint
        )
        add_scene_geom(
            body,
            type="cylinder",
            size=[0.03, (seat_z - 0.04) / 2],
            pos=[0, 0, (seat_z - 0.04) / 2],
            material=paint,
        )
