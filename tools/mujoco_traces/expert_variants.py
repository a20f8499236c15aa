"""The scripted push or pick-and-place expert of `record.py` in MuJoCo, with one of MuJoCo's contact settings
changed, to find which of them makes MuJoCo's pushed block slide where rapier's tips.

    .venv/bin/python tools/mujoco_traces/expert_variants.py [--env push] [--episodes 100] VARIANT...

Variants (each applied alone, after `gym.make`):
  default      nothing changed
  elliptic     elliptic friction cones instead of the pyramidal default
  multiccd     multi-point convex collision
  condim3      the fingers without torsional friction (condim 3; the model gives them 4)
  margin0      no contact margin (the robot's geoms have 1 mm)
  stiff-table  the table's and the object's contacts five times stiffer (solref 0.004 s instead of 0.02)

For each variant the last line printed is `VARIANT success_rate: X`, over episodes reset with seeds
0..episodes-1, as `agent expert` counts them.
"""
import argparse

import mujoco

import record

VARIANTS = ["default", "elliptic", "multiccd", "condim3", "margin0", "stiff-table"]


def apply(model, variant):
    """Changes `model` in place as `variant` says."""
    geom = lambda name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)  # noqa: E731
    if variant == "elliptic":
        model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    elif variant == "multiccd":
        model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_MULTICCD
    elif variant == "condim3":
        for side in "rl":
            model.geom_condim[geom(f"robot0:{side}_gripper_finger_link")] = 3
    elif variant == "margin0":
        model.geom_margin[:] = 0.0
    elif variant == "stiff-table":
        table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "table0")
        for i in range(model.ngeom):
            if model.geom_bodyid[i] == table or i == geom("object0"):
                model.geom_solref[i] = [0.004, 1.0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="push", choices=["push", "pick-place"])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("variants", nargs="+", choices=VARIANTS)
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    expert = record.ExpertPush if args.env == "push" else record.ExpertPick
    for variant in args.variants:
        runner = record.FetchRunner(args.env)
        apply(runner.env.unwrapped.model, variant)
        ok = sum(record.run_fetch_trace(runner, seed, expert())["success"] for seed in range(args.episodes))
        print(f"{variant} success_rate: {ok / args.episodes:.3f}")


if __name__ == "__main__":
    main()
