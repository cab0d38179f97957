"""PvP dish-rack simulator speed beside raw MuJoCo on the same model, in the same run.

Prints physics steps/s and wrist-camera render ms per frame for (a) the PvP task (impedance
controller at every physics step, ``env.step`` at 5 Hz with one wrist frame per step) and
(b) raw ``mujoco.mj_step`` with zero torques plus ``mujoco.Renderer`` on the compiled model,
and the ratio of their control-step throughputs (issue 10's goal: >= 0.5x raw).

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python plugins/pvp/benchmarks/sim.py [--steps 25]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from robossl_pvp.tasks import make_dish_rack


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=25, help="5 Hz control steps to time")
    parser.add_argument("--image-size", type=int, default=128)
    args = parser.parse_args()
    env = make_dish_rack(num_plates=3, image_size=args.image_size, random_state=0)
    env.reset()
    substeps = round(env.task.control_timestep / env.physics.model.opt.timestep)

    start = time.perf_counter()
    for _ in range(args.steps):
        env.step(np.zeros(7))
    task_s = time.perf_counter() - start

    model = env.physics.model.ptr
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = int(env.physics.bind(env.task.panda.wrist_camera).element_id)
    renderer = mujoco.Renderer(model, args.image_size, args.image_size)
    physics_s = render_s = 0.0
    for _ in range(args.steps):
        start = time.perf_counter()
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        physics_s += time.perf_counter() - start
        start = time.perf_counter()
        renderer.update_scene(data, camera=camera)
        renderer.render()
        render_s += time.perf_counter() - start
    raw_s = physics_s + render_s

    start = time.perf_counter()
    for _ in range(args.steps):
        env.physics.render(args.image_size, args.image_size, camera_id=camera)
    task_render_s = time.perf_counter() - start

    steps = args.steps * substeps
    print(
        f"dish rack, {args.steps} control steps x {substeps} physics steps, "
        f"{args.image_size}x{args.image_size} wrist frames"
    )
    print(
        f"  raw MuJoCo  mj_step: {steps / physics_s:9.0f} steps/s   "
        f"mujoco.Renderer: {1e3 * render_s / args.steps:6.2f} ms/frame"
    )
    print(
        f"  PvP task    env.step (controller + frame): {steps / task_s:9.0f} steps/s   "
        f"physics.render: {1e3 * task_render_s / args.steps:6.2f} ms/frame"
    )
    print(
        f"  control-step throughput: task {args.steps / task_s:.1f}/s, raw "
        f"{args.steps / raw_s:.1f}/s, ratio {raw_s / task_s:.2f}x (goal >= 0.5x)"
    )


if __name__ == "__main__":
    main()
