"""The reference gallery of section 6.3.2: a folder of images with optional JSON sidecars.

:class:`Gallery` reads any folder of images (a user's photos: any size or aspect ratio);
files it cannot decode are skipped with one warning that lists them, and a folder without a
single image is a :class:`~robossl.errors.ConfigError` naming it. An image ``0007.png`` may
have a sidecar ``0007.json`` (``0007.png.json`` is read too)::

    {"caption_inputs": {"objects": [...], "people": 1, "emotion": "happy", "pose": {...}, ...},
     "ground_truth": {"T_world_camera": [[...]], "K": [[...]], "keypoints": {name: [x, y, z]},
                      "keypoints_px": {name: [u, v]}, "visible": {name: bool},
                      "masks": "0007.masks.npz"}}

Ground truth is for evaluation only; captioning and retrieval read ``caption_inputs``.

:func:`generate_gallery` renders the project's gallery from the studio (the dissertation used
75 curated photos): varied scenes, mannequin poses for all three emotion categories and
camera poses, several views per scene. It writes into a temporary sibling folder and
renames it into place, so an interrupted run never leaves a half gallery under the name.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from robossl.errors import ConfigError
from robossl.io import atomic_folder
from robossl.validation import PositiveInt, validated
from robossl_photobot import camera as cam

__all__ = ["Gallery", "GalleryImage", "generate_gallery"]

_SIDECAR_SUFFIXES = (".json", ".npz")


@dataclass(frozen=True)
class GalleryImage:
    """One gallery image and what its sidecar says (empty dicts without one).

    Attributes:
        path: the image file.
        height, width: its size in pixels.
        caption_inputs: the sidecar's ``caption_inputs``.
        ground_truth: the sidecar's ``ground_truth`` (evaluation only), or None.
    """

    path: Path
    height: int
    width: int
    caption_inputs: dict
    ground_truth: dict | None

    @property
    def name(self) -> str:
        """The file name (the image's id in the gallery)."""
        return self.path.name

    def rgb(self) -> np.ndarray:
        """The image, ``(H, W, 3)`` uint8 RGB (grey and alpha images are converted)."""
        return _read_rgb(self.path)

    def masks(self) -> dict[str, np.ndarray]:
        """Class name -> ``(H, W)`` bool mask from the ground truth; {} without one."""
        name = (self.ground_truth or {}).get("masks")
        if not name:
            return {}
        with np.load(self.path.parent / name) as data:
            return {key: data[key].astype(bool) for key in data.files}


class Gallery:
    """The images of ``folder`` (not its subfolders), sorted by name.

    Raises:
        ConfigError: the folder does not exist or holds no readable image.
    """

    def __init__(self, folder: str | os.PathLike[str]):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise ConfigError(f"gallery folder {self.folder} does not exist or is not a folder")
        images, skipped = [], []
        for path in sorted(p for p in self.folder.iterdir() if p.is_file()):
            if path.name.startswith(".") or path.name.endswith(_SIDECAR_SUFFIXES):
                continue
            rgb = _read_rgb(path)
            if rgb is None:
                skipped.append(path.name)
                continue
            sidecar, problem = _read_sidecar(path)
            if problem:
                skipped.append(problem)
            images.append(
                GalleryImage(
                    path,
                    rgb.shape[0],
                    rgb.shape[1],
                    dict(sidecar.get("caption_inputs") or {}),
                    sidecar.get("ground_truth"),
                )
            )
        self.skipped = skipped
        if skipped:
            warnings.warn(
                f"gallery {self.folder}: skipped {len(skipped)} unreadable or non-image "
                f"file(s): {', '.join(skipped)}",
                stacklevel=2,
            )
        if not images:
            raise ConfigError(
                f"gallery folder {self.folder} holds no readable image (PNG, JPEG, ...); "
                "add images or generate one with robossl_photobot.gallery.generate_gallery"
            )
        self.images: list[GalleryImage] = images

    def __len__(self) -> int:
        return len(self.images)

    def __iter__(self) -> Iterator[GalleryImage]:
        return iter(self.images)

    def __getitem__(self, index: int) -> GalleryImage:
        return self.images[index]


def _read_rgb(path: Path) -> np.ndarray | None:
    """RGB uint8 of an image file, None when OpenCV cannot decode it."""
    data = np.fromfile(path, np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    return None if image is None else cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def _read_sidecar(path: Path) -> tuple[dict, str | None]:
    """The image's sidecar (``{}`` without one) and, if it is broken, why."""
    for candidate in (path.with_suffix(".json"), path.with_name(path.name + ".json")):
        if candidate.is_file():
            try:
                data = json.loads(candidate.read_text())
            except (OSError, UnicodeDecodeError, json.JSONDecodeError):
                return {}, f"{candidate.name} (not JSON; {path.name} kept without metadata)"
            if not isinstance(data, dict):
                return (
                    {},
                    f"{candidate.name} (not a JSON object; {path.name} kept without metadata)",
                )
            return data, None
    return {}, None


@validated
def generate_gallery(
    folder: str | os.PathLike[str],
    num_images: PositiveInt = 75,
    image_size: PositiveInt = 128,
    seed: int = 0,
    views_per_scene: PositiveInt = 3,
    width: PositiveInt | None = None,
    studio: Callable | None = None,
) -> Gallery:
    """Render a gallery of studio photos with caption inputs and ground truth.

    Scenes cycle through the three emotion categories (a random catalogue scene with a
    posed mannequin) and, every fourth scene, an object preset of Fig 6.7 without a person;
    each scene is photographed from ``views_per_scene`` camera poses aimed at its subject.

    Args:
        folder: the gallery folder to create (must not exist, or be empty).
        num_images: images to render (>= 75 for the paper's gallery size).
        image_size: image height (and width unless ``width`` is given), pixels.
        seed: the whole gallery is a function of it.
        views_per_scene: camera poses per scene.
        width: image width, pixels.
        studio: makes each scene's studio (a simulator spec; None: ``make_studio``), called
            with ``image_size``, ``width``, ``random_state`` and ``scene`` or ``emotion``.

    Raises:
        ConfigError: ``folder`` exists and is not empty.
    """
    from robossl_photobot.entities import EMOTIONS
    from robossl_photobot.studio import make_studio

    studio = studio or make_studio

    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise ConfigError(
            f"gallery folder {folder} already exists and is not empty; remove it or pick another"
        )
    rs = np.random.RandomState(seed)
    presets = (
        "mug_and_book",
        "plate_and_utensils",
        "mug_and_book_distractors",
        "plate_and_utensils_distractors",
    )
    with atomic_folder(folder) as work:
        index, scene_index = 0, 0
        while index < num_images:
            scene_seed = int(rs.randint(2**31))
            size = {"image_size": image_size, "width": width, "random_state": scene_seed}
            if scene_index % 4 == 3:
                env = studio(**size, scene=presets[(scene_index // 4) % 4])
            else:
                env = studio(**size, emotion=EMOTIONS[scene_index % 3])
            for _ in range(min(views_per_scene, num_images - index)):
                _photograph(env, rs, work, f"{index:04d}", scene_index)
                index += 1
            scene_index += 1
    return Gallery(folder)


def _photograph(env, rs: np.random.RandomState, folder: Path, stem: str, scene_id: int) -> None:
    """Aim the camera at the scene's subject from a random reachable pose and save a photo;
    ``scene_id`` (ground truth) says which photos show the same scene."""
    task, physics = env.task, env.physics
    info = task.scene_info()
    subject = np.array([1.25, 0.0, 1.0]) if info.people else np.array([0.85, 0.0, 0.74])
    for _ in range(4):
        eye = rs.uniform([0.3, -0.3, 0.95], [0.5, 0.3, 1.3])
        target = subject + rs.uniform(-0.08, 0.08, 3)
        pose = cam.look_at(eye, target) @ _roll(np.deg2rad(rs.uniform(-6, 6)))
        if task.move_camera(physics, pose).reached:
            break
    view = task.view(physics)
    K = task.intrinsics()
    keypoints = task.keypoints(physics)
    names = list(keypoints)
    uv, _ = cam.project(np.array([keypoints[n] for n in names]), K, view.T_world_camera)
    visible = {}
    for name, (u, v) in zip(names, uv, strict=True):
        category = "person" if name.startswith("person/") else name.rsplit("_", 1)[0]
        inside = (
            np.isfinite(u)
            and 0 <= round(u) < view.rgb.shape[1]
            and 0 <= round(v) < view.rgb.shape[0]
        )
        visible[name] = bool(
            inside and view.names[int(view.segmentation[round(v), round(u)])] == category
        )
    masks = {name: np.zeros(view.segmentation.shape, bool) for name in set(view.names.values())}
    for segment, name in view.names.items():
        masks[name] |= view.segmentation == segment
    np.savez_compressed(folder / f"{stem}.masks.npz", **masks)
    cv2.imwrite(str(folder / f"{stem}.png"), view.rgb[..., ::-1])
    sidecar = {
        "caption_inputs": {
            "objects": info.objects,
            "people": info.people,
            "emotion": info.emotion,
            "pose": info.pose,
            "scene": info.scene,
            "colours": info.colours,
        },
        "ground_truth": {
            "scene_id": int(scene_id),
            "T_world_camera": view.T_world_camera.tolist(),
            "K": K.tolist(),
            "keypoints": {n: keypoints[n].tolist() for n in names},
            "keypoints_px": {n: [float(a), float(b)] for n, (a, b) in zip(names, uv, strict=True)},
            "visible": visible,
            "masks": f"{stem}.masks.npz",
        },
    }
    (folder / f"{stem}.json").write_text(json.dumps(sidecar, indent=1))


def _roll(angle: float) -> np.ndarray:
    """A rotation about the camera's optical axis (right-multiplied onto a camera pose)."""
    T = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    T[:2, :2] = [[c, -s], [s, c]]
    return T
