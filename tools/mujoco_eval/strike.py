"""Compares a slide (or push) policy's strikes and landings in two rollouts from the same start.

    python tools/mujoco_eval/strike.py --run RUN_DIR [--checkpoint last|best] [--episodes 100] [--seed 0]
        [--reference mujoco|rapier] [--replay rapier|mujoco] [--shift METRES]
        [--puck-reset rapier] [--multiccd] [--elliptic] [--substeps N] [--closed-loop]

Episode i runs the run's policy in the reference simulator (gymnasium-robotics' MuJoCo task by default,
reset with seed `seed + i`) and replays the same actions, open loop, in the replay simulator
(`fetch_rapier`'s env with the physics the run trained in, by default), reset to the reference's object
position and goal. The strike is the first step at which the reference's object has moved 1 cm; its launch
velocity is the object's mean velocity over the two steps after it (80 ms). Printed, as medians over the
episodes with a strike: the launch speed in each rollout and their ratio (with its quartiles), the gripper's
speed on the table over the step into the strike and the launch's ratio to it, the launch direction of the
replay minus the reference's, how far apart the two grippers are at the step before the strike and how much
their offsets from the object on the table differ, the ratio of the distances travelled over the next 10
steps, each rollout's travel from 12 steps after the strike to the episode's end (the end of the glide and
the creep), each rollout's whole slide over its own launch speed squared (1 / (2 mu g) for an object that
Coulomb friction stops) and their ratio, the success of both rollouts, and the end distance between the two
objects. So a closed-loop transfer
gap can be split into the strike and the slide after it, on the states the policy itself visits.

`--closed-loop` runs the policy in the replay simulator too, on the replay's own observations, from the
reference's start: so the two success rates are the policy's in each simulator on the same starts, and the
landings show whether one simulator's pucks stop short of the goal more often than the other's.

For each rollout it also prints where the object came to rest against the goal, along the line from the
object's start to the goal (positive past the goal) and across it, and how many of the failures ended
short of the goal and how many past it.

`--shift METRES` starts the replay's object that far from the reference's, in a direction drawn per episode.
With the replay in the reference's own simulator (`--reference mujoco --replay mujoco`, or both rapier), it
measures how far a perturbation that small carries the object by the episode's end: the floor under any
comparison of two simulators, episode by episode.

`--puck-reset rapier` resets MuJoCo's object as `fetch_rapier` does (at fetch_rapier's `height_offset`,
upright, at rest; MuJoCo's starts settled from its setup steps) before the policy's first action, to measure
whether the start matters. `--multiccd` and `--elliptic` set those MuJoCo contact options (see eval.py) in
every MuJoCo rollout; `--substeps N` the rapier steps per action of every fetch_rapier rollout. The last
line is `open_loop_end_distance_median_m: X` (`closed_loop_...` with `--closed-loop`).
"""

from __future__ import annotations

import argparse

import numpy as np

import fetch_rapier
from eval import mujoco_env, rapier_env  # this folder's eval.py: each simulator's env, as eval.py makes it

#: Seconds per env step in both simulators' Fetch tasks.
STEP_S = 0.04


def start_of(obs: dict) -> dict:
    """The object's position on the table and the goal of an observation, as `fetch_rapier`'s reset options."""
    return {"object_xy": [float(x) for x in obs["observation"][3:5]],
            "goal": [float(x) for x in obs["desired_goal"]]}


def reset_to(simulator: str, env, seed: int, start: dict | None, rapier_start_z: float | None) -> dict:
    """Resets `env` with `seed`, then (where given) moves its object to `start`'s position and its goal to
    `start`'s goal. `rapier_start_z` (MuJoCo only) starts MuJoCo's object as fetch_rapier's reset does:
    at that height, upright, at rest, rather than settled by gymnasium-robotics' setup steps."""
    obs, _ = env.reset(seed=seed)
    if simulator == "rapier":
        # A reset with options, even to its own start, so that an unshifted replay starts identically.
        return env.reset(seed=seed, options=start if start is not None else start_of(obs))[0]
    if start is None and rapier_start_z is None:
        return obs
    import mujoco

    u = env.unwrapped
    qpos = u._utils.get_joint_qpos(u.model, u.data, "object0:joint").copy()
    if rapier_start_z is not None:
        qpos[2] = rapier_start_z
        qpos[3:] = [1.0, 0.0, 0.0, 0.0]
        u._utils.set_joint_qvel(u.model, u.data, "object0:joint", np.zeros(6))
    if start is not None:
        qpos[:2] = start["object_xy"]
        u.goal = np.array(start["goal"], dtype=u.goal.dtype)
    u._utils.set_joint_qpos(u.model, u.data, "object0:joint", qpos)
    mujoco.mj_forward(u.model, u.data)
    return u._get_obs()


def landing(path: np.ndarray, goal: list) -> tuple[float, float]:
    """Where the object's path ended against the goal, on the table: along the line from the object's start
    to the goal (positive past the goal) and across it (positive to the line's left)."""
    line = np.asarray(goal[:2]) - path[0]
    unit = line / max(np.linalg.norm(line), 1e-9)
    miss = path[-1] - np.asarray(goal[:2])
    return float(miss @ unit), float(unit[0] * miss[1] - unit[1] * miss[0])


def main() -> None:
    """Parses the flags, runs the episodes in both rollouts and prints the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", required=True, help="run folder with config.json and checkpoint.safetensors")
    parser.add_argument("--checkpoint", choices=["last", "best"], default="last",
                        help="where training stands (last) or the best-scoring epoch's policy (best)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed + i")
    parser.add_argument("--reference", choices=["mujoco", "rapier"], default="mujoco",
                        help="the simulator the policy runs in, closed loop")
    parser.add_argument("--replay", choices=["rapier", "mujoco"], default="rapier",
                        help="the simulator its actions are replayed in, open loop")
    parser.add_argument("--closed-loop", action="store_true",
                        help="run the policy in the replay simulator too, closed loop, instead of replaying actions")
    parser.add_argument("--shift", type=float, default=0.0,
                        help="metres between the replay's object start and the reference's (default 0)")
    parser.add_argument("--puck-reset", choices=["mujoco", "rapier"], default="mujoco",
                        help="where MuJoCo's object starts: its own settled reset, or fetch_rapier's")
    parser.add_argument("--multiccd", action="store_true", help="MuJoCo: multi-point convex collision (diagnosis)")
    parser.add_argument("--elliptic", action="store_true", help="MuJoCo: elliptic friction cones (diagnosis)")
    parser.add_argument("--substeps", type=int, metavar="N",
                        help="fetch_rapier: rapier steps per action instead of the run's (diagnosis)")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.substeps is not None and args.substeps < 1:
        parser.error(f"--substeps {args.substeps}: must be a positive integer")
    if not 0.0 <= args.shift <= 0.01:
        parser.error(f"--shift {args.shift}: must lie between 0 and 0.01 m")

    policy = fetch_rapier.load_policy(args.run, checkpoint=args.checkpoint)
    if policy.task not in ("slide", "push"):
        parser.error(f"--run {args.run}: a {policy.task} run; strikes are measured for slide and push")

    def make(simulator: str):
        if simulator == "rapier":
            return rapier_env(policy, args.substeps)
        return mujoco_env(policy, multiccd=args.multiccd, elliptic=args.elliptic)

    reference, replay = make(args.reference), make(args.replay)
    rapier_start_z = None
    if args.puck_reset == "rapier":
        # fetch_rapier's resting height, from whichever side already is a fetch_rapier env.
        rapier_side = {args.reference: reference, args.replay: replay}.get("rapier")
        if rapier_side is None:
            rapier_side = rapier_env(policy, args.substeps)
        rapier_start_z = rapier_side.unwrapped.height_offset
    rng = np.random.default_rng(args.seed)

    strikes, successes, end_distances, landings = [], [], [], []
    for i in range(args.episodes):
        obs_a = reset_to(args.reference, reference, args.seed + i, None, rapier_start_z)
        start = start_of(obs_a)
        angle = rng.uniform(0.0, 2.0 * np.pi)
        x, y = start["object_xy"]
        start["object_xy"] = [x + args.shift * np.cos(angle), y + args.shift * np.sin(angle)]
        obs_b = reset_to(args.replay, replay, args.seed + i, start, rapier_start_z)
        seen_a, seen_b = [obs_a["observation"]], [obs_b["observation"]]
        info_a, info_b = {}, {}
        for _ in range(reference.spec.max_episode_steps):
            action = policy(obs_a)
            action_b = policy(obs_b) if args.closed_loop else action
            obs_a, _, _, _, info_a = reference.step(action)
            obs_b, _, _, _, info_b = replay.step(action_b)
            seen_a.append(obs_a["observation"])
            seen_b.append(obs_b["observation"])
        # Observation columns 0-2 are the gripper's position, 3-5 the object's.
        seen_a, seen_b = np.array(seen_a), np.array(seen_b)
        path_a, path_b = seen_a[:, 3:5], seen_b[:, 3:5]
        grip_a, grip_b = seen_a[:, :3], seen_b[:, :3]
        successes.append((float(info_a.get("is_success", 0.0)), float(info_b.get("is_success", 0.0))))
        end_distances.append(float(np.linalg.norm(path_a[-1] - path_b[-1])))
        landings.append((landing(path_a, start["goal"]), landing(path_b, start["goal"])))
        moved = np.linalg.norm(path_a - path_a[0], axis=1) > 0.01
        last = len(path_a) - 1
        s = int(np.argmax(moved))
        if not moved[s] or s + 2 > last:
            continue
        v_a = (path_a[s + 2] - path_a[s]) / (2 * STEP_S)
        v_b = (path_b[s + 2] - path_b[s]) / (2 * STEP_S)
        later = min(s + 12, last)
        travel_a = np.linalg.norm(path_a[later] - path_a[s + 2])
        travel_b = np.linalg.norm(path_b[later] - path_b[s + 2])
        # What the puck does after its first 12 steps: the end of its glide and its creep.
        late_a = np.linalg.norm(path_a[last] - path_a[later])
        late_b = np.linalg.norm(path_b[last] - path_b[later])
        # The whole slide over the launch speed squared: 1 / (2 mu g) for a puck that stops by Coulomb.
        whole_a = np.linalg.norm(path_a[last] - path_a[s]) / max(float(np.dot(v_a, v_a)), 1e-9)
        whole_b = np.linalg.norm(path_b[last] - path_b[s]) / max(float(np.dot(v_b, v_b)), 1e-9)
        turn = np.degrees(np.arctan2(v_b[1], v_b[0]) - np.arctan2(v_a[1], v_a[0]))
        turn = (turn + 180.0) % 360.0 - 180.0
        # Where the gripper met the object: the two rollouts' gripper positions, and the gripper's offset
        # from the object, at the step before the object moved 1 cm.
        hit = max(s - 1, 0)
        grip_apart = np.linalg.norm(grip_b[hit] - grip_a[hit])
        offset_a = grip_a[hit, :2] - path_a[hit]
        offset_b = grip_b[hit, :2] - path_b[hit]
        # The turn that the gripper's bearing to the object predicts, for a strike along that line.
        bearing = np.degrees(np.arctan2(-offset_b[1], -offset_b[0]) - np.arctan2(-offset_a[1], -offset_a[0]))
        bearing = (bearing + 180.0) % 360.0 - 180.0
        # The gripper's speed on the table over the step into the strike: what the puck is hit with.
        before = max(hit - 1, 0)
        hit_a = np.linalg.norm(grip_a[hit, :2] - grip_a[before, :2]) / STEP_S
        hit_b = np.linalg.norm(grip_b[hit, :2] - grip_b[before, :2]) / STEP_S
        strikes.append((np.linalg.norm(v_a), np.linalg.norm(v_b), turn, travel_a, travel_b, grip_apart,
                        np.linalg.norm(offset_b - offset_a), bearing, hit_a, hit_b, late_a, late_b, whole_a,
                        whole_b))

    success = np.array(successes)
    a, b = f"reference {args.reference}", f"replay {args.replay}"
    print(f"run: {args.run} ({policy.task}, MuJoCo id {policy.gym_id}), episodes {args.episodes}, "
          f"seeds {args.seed}..{args.seed + args.episodes - 1}, puck reset: {args.puck_reset}")
    mode = "the policy, closed loop" if args.closed_loop else "the same actions, open loop"
    print(f"{a}, {b} ({mode}), replay's object shifted {args.shift:g} m; mujoco contact options: multiccd "
          f"{args.multiccd}, elliptic cones {args.elliptic}; rapier substeps {args.substeps or policy.substeps}")
    print(f"reference_success_rate: {success[:, 0].mean():.3f}")
    if args.closed_loop:
        print(f"replay_closed_loop_success_rate: {success[:, 1].mean():.3f}")
    else:
        print(f"replay_same_actions_success_rate: {success[:, 1].mean():.3f}")
    land = np.array(landings)
    for side, name in ((0, a), (1, b)):
        along, across = 1e3 * land[:, side, 0], 1e3 * np.abs(land[:, side, 1])
        failed = success[:, side] < 0.5
        print(f"{name} landing against the goal: along the start-goal line median {np.median(along):+.1f} mm "
              f"(quartiles {np.percentile(along, 25):+.1f}, {np.percentile(along, 75):+.1f}; positive past "
              f"the goal), across it median {np.median(across):.1f} mm; failures {int(failed.sum())}: "
              f"{int((failed & (along < 0)).sum())} short of the goal, {int((failed & (along >= 0)).sum())} past it")
    if strikes:
        r = np.array(strikes)
        ratio = r[:, 1] / r[:, 0]
        moving = r[:, 3] > 1e-3
        print(f"episodes with a strike: {len(r)}")
        print(f"launch speed median: {a} {np.median(r[:, 0]):.3f} m/s, {b} {np.median(r[:, 1]):.3f} m/s; "
              f"ratio replay/reference median {np.median(ratio):.3f} (quartiles {np.percentile(ratio, 25):.3f}, "
              f"{np.percentile(ratio, 75):.3f})")
        hitting = (r[:, 8] > 1e-3) & (r[:, 9] > 1e-3)
        if hitting.any():
            print(f"gripper speed into the strike: median {a} {np.median(r[hitting, 8]):.3f} m/s, {b} "
                  f"{np.median(r[hitting, 9]):.3f} m/s; ratio replay/reference median "
                  f"{np.median(r[hitting, 9] / r[hitting, 8]):.3f}; launch over gripper speed, replay/reference "
                  f"median {np.median((r[hitting, 1] / r[hitting, 9]) / (r[hitting, 0] / r[hitting, 8])):.3f}")
        print(f"launch direction replay minus reference: median {np.median(r[:, 2]):.2f} deg (quartiles "
              f"{np.percentile(r[:, 2], 25):.2f}, {np.percentile(r[:, 2], 75):.2f})")
        print(f"at the strike, grippers apart: median {1e3 * np.median(r[:, 5]):.1f} mm; the gripper's offset "
              f"from the object on the table, replay minus reference: median {1e3 * np.median(r[:, 6]):.1f} mm")
        if len(r) > 2 and r[:, 2].std() > 0 and r[:, 7].std() > 0:
            print(f"launch direction against the turn of the gripper's bearing to the object: correlation "
                  f"{np.corrcoef(r[:, 2], r[:, 7])[0, 1]:.2f}")
        if moving.any():
            print(f"distance over the next 10 steps, replay/reference: median "
                  f"{np.median(r[moving, 4] / r[moving, 3]):.3f}")
        for column, name in ((10, a), (11, b)):
            late = 1e3 * r[:, column]
            print(f"{name} travel from 12 steps after the launch to the end: median {np.median(late):.1f} mm "
                  f"(quartiles {np.percentile(late, 25):.1f}, {np.percentile(late, 75):.1f}; 90th percentile "
                  f"{np.percentile(late, 90):.1f})")
        print(f"the whole slide over the launch speed squared (s^2/m): median {a} {np.median(r[:, 12]):.3f}, "
              f"{b} {np.median(r[:, 13]):.3f}; ratio replay/reference median {np.median(r[:, 13] / r[:, 12]):.3f}")
    loop = "closed_loop" if args.closed_loop else "open_loop"
    print(f"{loop}_end_distance_median_m: {np.median(end_distances):.4f}")


if __name__ == "__main__":
    main()
