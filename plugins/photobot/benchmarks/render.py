"""Render cost of the PhotoBot studio's RGB-D view beside a raw MuJoCo render of the same model.

``Studio.view`` renders three passes from the arm camera (RGB, depth, segmentation) and maps
geoms to segment ids; the baseline is one plain ``mujoco.Renderer`` RGB render of the same
compiled model and camera in the same run, so the overhead of the view over MuJoCo itself
reads directly. Best of ``--repeats`` after a warm-up (see ``robossl.benchmarking.best_time``); the
``move`` row is one ``move_camera`` (``robossl_robots.reach.reachable_configuration``:
random-seed restarts of the batched local solver, then joint-limit and collision checks),
timed after a first move has warmed it up.

  MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python plugins/photobot/benchmarks/render.py
  MUJOCO_GL=egl .venv/bin/python plugins/photobot/benchmarks/render.py --sizes 128,480 --repeats 20
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from robossl.benchmarking import best_time  # noqa: E402
from robossl_photobot import camera as cam  # noqa: E402
from robossl_photobot.studio import SCENE_CENTRE, make_studio  # noqa: E402


def time_views(size: int, repeats: int, scene: str):
    """``(env, studio view seconds, raw render seconds)`` at image height ``size`` (4:3)."""
    width = size * 4 // 3
    env = make_studio(image_size=size, width=width, random_state=0, scene=scene)
    task, physics = env.task, env.physics
    view_s = best_time(lambda: task.view(physics), repeats, warmup=2)
    renderer = mujoco.Renderer(physics.model.ptr, size, width)

    def raw():
        renderer.update_scene(physics.data.ptr, camera=task.arm.camera_id)
        return renderer.render()

    raw_s = best_time(raw, repeats, warmup=2)
    renderer.close()
    return env, view_s, raw_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="64,128,256", help="image heights, comma-separated")
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--scene", default="human_and_cellphone")
    args = parser.parse_args()
    print(f"MUJOCO_GL={os.environ['MUJOCO_GL']}, scene {args.scene}, best of {args.repeats}")
    print(
        f"{'size':>9} | {'studio view (rgb+depth+seg) ms':>31} | {'raw mujoco rgb ms':>17} | ratio"
    )
    for size in (int(s) for s in args.sizes.split(",")):
        env, view_s, raw_s = time_views(size, args.repeats, args.scene)
        print(
            f"{size:>4}x{size * 4 // 3:<4} | {view_s * 1e3:31.2f} | {raw_s * 1e3:17.2f} | "
            f"{view_s / raw_s:5.2f}"
        )
    task, physics = env.task, env.physics
    task.move_camera(physics, cam.look_at([0.4, 0.1, 1.1], SCENE_CENTRE))  # warms the solver up
    targets = [cam.look_at([0.35 + 0.02 * i, -0.1, 1.05], SCENE_CENTRE) for i in range(2)]
    moves = iter(targets * (args.repeats + 2))
    move_s = best_time(lambda: task.move_camera(physics, next(moves)), min(args.repeats, 5))
    move = task.move_camera(physics, targets[0])
    print(
        f"move_camera: {move_s * 1e3:.0f} ms per move (solve, refine=True); "
        f"reach error {move.error_m * 1e3:.4f} mm, {move.error_deg:.5f} deg"
    )


if __name__ == "__main__":
    main()
