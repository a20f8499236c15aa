"""The pictures of fetch_rapier against MuJoCo's own rendering: the robot's and the object's masks of the
same states, from each task's default camera, compared by intersection over union.

The states are those of the recorded MuJoCo traces (tests/data/mujoco/manifest.json): each trace's
actions are replayed in gymnasium-robotics' (or Gymnasium's) task on MuJoCo and in fetch_rapier from the
same start. Every few steps fetch_rapier's state is set to MuJoCo's where the two simulators drift apart
(the object's pose; the half-cheetah's whole `qpos`; the arm follows MuJoCo's within millimetres on
its own), so that the pictures, not the physics, are compared, and MuJoCo's segmentation rendering
(`mujoco.Renderer`, `enable_segmentation_rendering`) and fetch_rapier's `render_mask` are taken from
the same camera:
gymnasium-robotics' default camera for the Fetch tasks, and for HalfCheetah-v5 Gymnasium's free camera
(distance 4, azimuth 90, elevation -45, looking at the median of the geoms' positions at the first
picture). A geom named `robot0:...` is the robot (every geom but the floor, for the half-cheetah), and
`object0` the object.

    MUJOCO_GL=egl .venv/bin/python tools/mujoco_render/compare.py [--size 480] [--every 5] [--save DIR]

It prints one line per task (states, robot IoU mean and minimum, object IoU mean and minimum) and, with
--save, writes each state's two masks side by side as PNG files.
"""
from __future__ import annotations

import argparse
import json
import struct
import zlib
from pathlib import Path

import gymnasium as gym
import gymnasium_robotics
import mujoco
import numpy as np
from gymnasium_robotics.utils import mujoco_utils

import fetch_rapier

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "mujoco"
GYM_IDS = {"reach": "FetchReach-v4", "push": "FetchPush-v4", "pick-place": "FetchPickAndPlace-v4", "slide": "FetchSlide-v4"}
#: fetch_rapier's mask values (`render_mask`).
ROBOT, OBJECT = 1, 2


def read_actions(name: str) -> np.ndarray:
    rows = (DATA / f"{name}.actions.csv").read_text().splitlines()[1:]
    return np.array([[float(v) for v in row.split(",")] for row in rows])


def iou(a: np.ndarray, b: np.ndarray) -> float | None:
    union = np.logical_or(a, b).sum()
    return None if union == 0 else float(np.logical_and(a, b).sum() / union)


def write_png(path: Path, masks: list[np.ndarray]) -> None:
    """Masks side by side: black nothing, grey the robot, red the object."""
    colours = np.array([[0, 0, 0], [170, 170, 170], [220, 40, 40]], np.uint8)
    image = np.concatenate([colours[np.where(m > OBJECT, 0, m)] for m in masks], axis=1)
    h, w, _ = image.shape
    raw = b"".join(b"\x00" + image[y].tobytes() for y in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


class MujocoMasks:
    """MuJoCo's segmentation of an environment's state from a free camera, as robot / object masks."""

    def __init__(self, model, size: int, robot, objects):
        self.renderer = mujoco.Renderer(model, size, size)
        self.renderer.enable_segmentation_rendering()
        geom = mujoco.mjtObj.mjOBJ_GEOM
        names = [mujoco.mj_id2name(model, geom, i) or "" for i in range(model.ngeom)]
        self.robot = np.array([robot(n) for n in names])
        self.object = np.array([n in objects for n in names])
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.option = mujoco.MjvOption()

    def aim(self, lookat, distance: float, azimuth: float, elevation: float) -> None:
        self.camera.lookat[:] = lookat
        self.camera.distance, self.camera.azimuth, self.camera.elevation = distance, azimuth, elevation

    def masks(self, model, data) -> np.ndarray:
        # After mj_step, the poses MuJoCo draws are those of the start of its last physics step:
        # mj_forward brings them to the state qpos holds, the one set on fetch_rapier's side.
        mujoco.mj_forward(model, data)
        self.renderer.update_scene(data, camera=self.camera, scene_option=self.option)
        seg = self.renderer.render()
        ids, types = seg[..., 0], seg[..., 1]
        is_geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
        safe = np.where(is_geom, ids, 0)
        out = np.zeros(ids.shape, np.uint8)
        out[is_geom & self.robot[safe]] = ROBOT
        out[is_geom & self.object[safe]] = OBJECT
        return out


def compare_fetch(task: str, cases: list[dict], size: int, every: int, save: Path | None) -> dict:
    env = gym.make(GYM_IDS[task])
    u = env.unwrapped
    mj = MujocoMasks(u.model, size, lambda n: n.startswith("robot0:"), {"object0"})
    config = u.mujoco_renderer.default_cam_config
    mj.aim(config["lookat"], config["distance"], config["azimuth"], config["elevation"])
    ours = fetch_rapier.FetchRapierEnv(task, render_mode="rgb_array", width=size, height=size)
    robot, obj = [], []
    for case in cases:
        actions = read_actions(case["name"])
        env.reset(seed=0)
        if case["object"] is not None:
            q = mujoco_utils.get_joint_qpos(u.model, u.data, "object0:joint").copy()
            q[:2] = case["object"][:2]
            mujoco_utils.set_joint_qpos(u.model, u.data, "object0:joint", q)
            mujoco_utils.set_joint_qvel(u.model, u.data, "object0:joint", np.zeros(6))
        if case["goal"] is not None:
            u.goal = np.array(case["goal"], dtype=np.float64)
        mujoco.mj_forward(u.model, u.data)
        u._render_callback()
        options = {"goal": case["goal"]}
        if case["object"] is not None:
            options["object_xy"] = case["object"][:2]
        ours.reset(seed=0, options=options)
        for t in range(len(actions) + 1):
            if t % every == 0:
                if case["object"] is not None:
                    ours._core.set_state([float(v) for v in mujoco_utils.get_joint_qpos(u.model, u.data, "object0:joint")])
                theirs, mine = mj.masks(u.model, u.data), ours.render_mask()
                robot.append(iou(theirs == ROBOT, mine == ROBOT))
                obj.append(iou(theirs == OBJECT, mine == OBJECT))
                if save is not None:
                    write_png(save / f"{case['name']}-{t:03d}.png", [theirs, mine])
            if t < len(actions):
                u.step(actions[t])
                ours.step(actions[t].astype(np.float32))
    return summary(task, robot, obj)


def compare_cheetah(cases: list[dict], size: int, every: int, save: Path | None) -> dict:
    env = gym.make("HalfCheetah-v5", reset_noise_scale=0.0)
    u = env.unwrapped
    mj = MujocoMasks(u.model, size, lambda n: n != "floor", set())
    ours = fetch_rapier.HalfCheetahRapierEnv(render_mode="rgb_array", width=size, height=size)
    robot = []
    for case in cases:
        actions = read_actions(case["name"])
        env.reset(seed=0)
        # Gymnasium's viewer looks at the median of the geoms' positions at its first picture.
        mj.aim(np.median(u.data.geom_xpos, axis=0), 4.0, 90.0, -45.0)
        # The traces start at MuJoCo's init_qpos, without reset noise (reset_noise_scale=0 there).
        ours._core.reset_exact(0)
        for t in range(len(actions) + 1):
            if t % every == 0:
                ours._core.set_state([float(v) for v in u.data.qpos], [float(v) for v in u.data.qvel])
                theirs = mj.masks(u.model, u.data)
                mine = ours._core.render_mask(size, size, None)
                robot.append(iou(theirs == ROBOT, mine == ROBOT))
                if save is not None:
                    write_png(save / f"{case['name']}-{t:03d}.png", [theirs, mine])
            if t < len(actions):
                u.step(actions[t])
                ours._core.step(actions[t].astype(np.float32))
    return summary("half-cheetah", robot, [])


def summary(task: str, robot: list, obj: list) -> dict:
    def stats(values):
        v = [x for x in values if x is not None]
        if not v:
            return 0, float("nan"), float("nan"), 0
        return len(v), float(np.mean(v)), float(np.min(v)), sum(x >= 0.9 for x in v)

    (n, r_mean, r_min, r_good), (m, o_mean, o_min, o_good) = stats(robot), stats(obj)
    line = f"{task}: {n} states, robot IoU mean {r_mean:.3f} min {r_min:.3f} ({r_good} at 0.9 or more)"
    if m:
        line += f"; object IoU, {m} states showing it: mean {o_mean:.3f} min {o_min:.3f} ({o_good} at 0.9 or more)"
    print(line, flush=True)
    return {"task": task, "robot": [n, r_mean, r_min, r_good], "object": [m, o_mean, o_min, o_good]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=480, help="frame width and height [480]")
    parser.add_argument("--every", type=int, default=5, help="compare every N-th step of each trace [5]")
    parser.add_argument("--save", type=Path, help="write each state's masks (MuJoCo's left) as PNG here")
    parser.add_argument("--tasks", default="reach,push,pick-place,slide,half-cheetah")
    args = parser.parse_args()
    gym.register_envs(gymnasium_robotics)
    if args.save is not None:
        args.save.mkdir(parents=True, exist_ok=True)
    manifest = json.loads((DATA / "manifest.json").read_text())
    for task in args.tasks.split(","):
        cases = [c for c in manifest if c["env"] == task]
        if task == "half-cheetah":
            compare_cheetah(cases, args.size, args.every, args.save)
        else:
            compare_fetch(task, cases, args.size, args.every, args.save)


if __name__ == "__main__":
    main()
