"""How far the object of a Fetch task (FetchSlide-v4's puck, FetchPush-v4's block) slides in MuJoCo when
launched at a set velocity, against Coulomb's `v² / (2 mu g)` (mu: the larger of the object's and the
table's friction, as MuJoCo combines them): with MuJoCo's default convex collision (one contact point per
convex pair) and with its multi-point one (`mjENBL_MULTICCD`), with the default pyramidal friction cone
or the elliptic one. The rapier side is `sim`'s test `a_launched_puck_stops_where_coulomb_friction_says`.

    .venv/bin/python tools/mujoco_traces/object_slide.py [--env FetchSlide-v4] [--steps 100] [--ensemble]

For each setting and launch velocity it prints the object's resting height, how far it has slid after 1 s
and after `--steps` control steps (40 ms each), and its speed then. The object is moved to (1.1, 0.6)
(slide) or (1.25, 0.6) (push), away from the gripper, and left 20 steps to settle before it is launched.

`--ensemble` launches FetchSlide-v4's puck 45 times under MuJoCo's default contacts instead: from
(1.6, 0.75), the table's far half, at 0.3-0.7 m/s in nine directions from -110 to 110 degrees (away from
the gripper, on the table for 2 s), and prints the mean distance after 1 s and 2 s and the mean creep
between them. One launch of a puck rocking on its rim point is chaotic (a micrometre moves where it
ends by centimetres); the means over many are what two simulators can share. The rapier side is `sim`'s
test `launched_pucks_creep_on_as_mujocos_after_friction_stops_them`.
"""
import argparse

import gymnasium as gym
import gymnasium_robotics
import mujoco
import numpy as np

gym.register_envs(gymnasium_robotics)

G = 9.81
#: Where the object is launched from, per task: on the table, away from the gripper.
START = {"FetchSlide-v4": (1.1, 0.6), "FetchPush-v4": (1.25, 0.6), "FetchPickAndPlace-v4": (1.25, 0.6)}
LAUNCHES = [(0.2, 0.0), (0.5, 0.0), (1.0, 0.0), (0.0, 1.0), (0.7, 0.7), (0.5, -0.2)]
SETTINGS = {
    "default": (False, False),
    "multiccd": (True, False),
    "multiccd+elliptic": (True, True),
}


def friction(m):
    """The sliding friction of the object on the table, combined by maximum as MuJoCo does."""
    geom = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)  # noqa: E731
    table = geom("table0")
    if table < 0:  # push and pick-and-place name the table's body, not its geom
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "table0")
        table = next(i for i in range(m.ngeom) if m.geom_bodyid[i] == body)
    return float(max(m.geom_friction[geom("object0")][0], m.geom_friction[table][0]))


def slide(env, start, launch, steps):
    """Resting height, distance after 25 steps and after `steps`, and the final speed of one launch."""
    m, d = env.model, env.data
    joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")
    qpos, qvel = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
    env.reset(seed=0)
    d.qpos[qpos : qpos + 2] = start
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


#: The ensemble's launches: start, speeds (m/s) and directions (degrees from +x).
ENSEMBLE_START = (1.6, 0.75)
ENSEMBLE_SPEEDS = [0.3, 0.4, 0.5, 0.6, 0.7]
ENSEMBLE_DIRECTIONS = [-110.0 + 27.5 * k for k in range(9)]


def ensemble():
    """The mean distance slid after 1 s and 2 s over the ensemble's launches, and the mean creep between."""
    env = gym.make("FetchSlide-v4").unwrapped
    runs = []
    for speed in ENSEMBLE_SPEEDS:
        for degrees in ENSEMBLE_DIRECTIONS:
            a = np.radians(degrees)
            _, after_1s, after_2s, _ = slide(env, ENSEMBLE_START, (speed * np.cos(a), speed * np.sin(a)), 50)
            runs.append((after_1s, after_2s))
    r = np.array(runs)
    print(f"mujoco {mujoco.__version__}, gymnasium-robotics {gymnasium_robotics.__version__}, FetchSlide-v4, "
          f"default contacts, {len(r)} launches")
    print(f"mean slid after 1 s: {r[:, 0].mean():.4f} m, after 2 s: {r[:, 1].mean():.4f} m, "
          f"creep between: mean {(r[:, 1] - r[:, 0]).mean():.4f} m, median {np.median(r[:, 1] - r[:, 0]):.4f} m")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="FetchSlide-v4", choices=sorted(START), help="the task")
    parser.add_argument("--steps", type=int, default=100, help="control steps after the launch (40 ms each)")
    parser.add_argument("--ensemble", action="store_true", help="FetchSlide-v4: the means over 45 launches")
    args = parser.parse_args()
    if args.ensemble:
        ensemble()
        return
    if args.steps < 25:
        parser.error("--steps must be at least 25")
    mu = friction(gym.make(args.env).unwrapped.model)
    print(f"mujoco {mujoco.__version__}, gymnasium-robotics {gymnasium_robotics.__version__}, {args.env}, mu {mu}")
    print("| contacts | launch (m/s) | rest z (m) | Coulomb (m) | slid after 1 s (m) | after "
          f"{args.steps * 0.04:.0f} s (m) | speed then (m/s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, (multiccd, elliptic) in SETTINGS.items():
        env = gym.make(args.env).unwrapped
        if multiccd:
            env.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_MULTICCD
        if elliptic:
            env.model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        for launch in LAUNCHES:
            z, after_1s, after, speed = slide(env, START[args.env], launch, args.steps)
            coulomb = (launch[0] ** 2 + launch[1] ** 2) / (2 * mu * G)
            print(f"| {name} | {launch[0]}, {launch[1]} | {z:.4f} | {coulomb:.3f} | {after_1s:.3f} | {after:.3f} | {speed:.3f} |")


if __name__ == "__main__":
    main()
