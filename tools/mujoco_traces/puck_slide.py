"""How far FetchSlide-v4's puck slides in MuJoCo when launched at a set velocity, against Coulomb's
`v² / (2 mu g)` (mu = 0.1, slide.xml's friction): with MuJoCo's default convex collision (one contact
point per geom pair) and with its multi-point one (`mjENBL_MULTICCD`), with the default pyramidal friction
cone or the elliptic one. The rapier side is `sim`'s test `a_launched_puck_stops_where_coulomb_friction_says`.

    .venv/bin/python tools/mujoco_traces/puck_slide.py [--steps 100]

For each setting and launch velocity it prints the puck's resting height, how far it has slid after 1 s
and after `--steps` control steps (40 ms each), and its speed then. The puck is moved to (1.1, 0.6), away
from the gripper, and left 20 steps to settle before it is launched.
"""
import argparse

import gymnasium as gym
import gymnasium_robotics
import mujoco
import numpy as np

gym.register_envs(gymnasium_robotics)

MU, G = 0.1, 9.81
LAUNCHES = [(0.2, 0.0), (0.5, 0.0), (1.0, 0.0), (0.0, 1.0), (0.7, 0.7), (0.5, -0.2)]
SETTINGS = {
    "default": (False, False),
    "multiccd": (True, False),
    "multiccd+elliptic": (True, True),
}


def slide(env, launch, steps):
    """Resting height, distance after 25 steps and after `steps`, and the final speed of one launch."""
    m, d = env.model, env.data
    joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")
    qpos, qvel = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
    env.reset(seed=0)
    d.qpos[qpos : qpos + 2] = [1.1, 0.6]
    mujoco.mj_forward(m, d)
    for _ in range(20):
        env.step(np.zeros(4))
    start = d.qpos[qpos : qpos + 3].copy()
    d.qvel[qvel : qvel + 2] = launch
    distances = []
    for _ in range(steps):
        env.step(np.zeros(4))
        distances.append(float(np.linalg.norm(d.qpos[qpos : qpos + 2] - start[:2])))
    speed = float(np.linalg.norm(d.qvel[qvel : qvel + 2]))
    return start[2], distances[min(24, steps - 1)], distances[-1], speed


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=100, help="control steps after the launch (40 ms each)")
    args = parser.parse_args()
    if args.steps < 25:
        parser.error("--steps must be at least 25")
    print(f"mujoco {mujoco.__version__}, gymnasium-robotics {gymnasium_robotics.__version__}")
    print("| contacts | launch (m/s) | rest z (m) | Coulomb (m) | slid after 1 s (m) | after "
          f"{args.steps * 0.04:.0f} s (m) | speed then (m/s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, (multiccd, elliptic) in SETTINGS.items():
        env = gym.make("FetchSlide-v4").unwrapped
        if multiccd:
            env.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_MULTICCD
        if elliptic:
            env.model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        for launch in LAUNCHES:
            z, after_1s, after, speed = slide(env, launch, args.steps)
            coulomb = (launch[0] ** 2 + launch[1] ** 2) / (2 * MU * G)
            print(f"| {name} | {launch[0]}, {launch[1]} | {z:.4f} | {coulomb:.3f} | {after_1s:.3f} | {after:.3f} | {speed:.3f} |")


if __name__ == "__main__":
    main()
