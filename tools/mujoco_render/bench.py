"""Frames per second of MuJoCo's offscreen rendering (the `rgb_array` of gymnasium-robotics' and
Gymnasium's environments), the side-by-side baseline of `agent bench render`: the same task, the same
size, one random-action episode's states drawn over and over.

    MUJOCO_GL=egl LP_NUM_THREADS=1 .venv/bin/python tools/mujoco_render/bench.py --env FetchPickAndPlace-v4 --frames 500

With Mesa's software EGL (llvmpipe), LP_NUM_THREADS=1 keeps the drawing on one core, as the other side.
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import gymnasium_robotics
import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="FetchPickAndPlace-v4")
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--size", type=int, default=480)
    args = parser.parse_args()
    gym.register_envs(gymnasium_robotics)
    env = gym.make(args.env, render_mode="rgb_array", width=args.size, height=args.size)
    env.reset(seed=0)
    u = env.unwrapped
    states = []
    for _ in range(50):
        env.step(env.action_space.sample())
        states.append((u.data.qpos.copy(), u.data.qvel.copy()))
    env.render()  # the first picture makes the context
    start = time.perf_counter()
    for i in range(args.frames):
        qpos, qvel = states[i % len(states)]
        u.data.qpos[:], u.data.qvel[:] = qpos, qvel
        frame = env.render()
    seconds = time.perf_counter() - start
    assert frame.shape == (args.size, args.size, 3) and np.asarray(frame).dtype == np.uint8
    print(f"env: {args.env}")
    print(f"frame: {args.size} x {args.size}")
    print(f"frames_per_sec: {args.frames / seconds:.1f}")


if __name__ == "__main__":
    main()
