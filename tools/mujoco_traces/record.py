#!/usr/bin/env python3
"""Record MuJoCo reference traces for the pure-Rust Fetch / HalfCheetah models.

This tool sits outside the Rust build.  It drives the *original* MuJoCo
environments (gymnasium-robotics Fetch*-v4, gymnasium HalfCheetah-v5) with
fixed or scripted, closed-loop action sequences and writes, per trace:

  <name>.actions.csv   the actions applied, one row per step
  <name>.trace.csv     the observation after reset (t=0) and after every step

plus

  manifest.json        one entry per trace (env, gym id, exact start object xy
                       and goal, number of steps, kind, description)
  facts.json           model facts read from the live MuJoCo model after reset
                       (timestep, substeps, body poses/masses/inertias, geoms,
                       joints, actuators, weld, initial gripper/object position,
                       the scripted experts' success rates over 200 seeds, ...)

The Rust side replays the action files from the same start state and compares
its own trajectories with the traces.  See tools/mujoco_traces/README.md for
the formats and the exact scripted-expert logic.

Run (from the repository root):

    python -m venv .venv && .venv/bin/pip install -r tools/mujoco_traces/requirements.txt \
        && .venv/bin/python tools/mujoco_traces/record.py

Options: --out DIR (default tests/data/mujoco), --eval-seeds N (default 200).

Versions: see requirements.txt (the data was recorded with mujoco 3.3.7).
With mujoco 4.x, gymnasium-robotics 1.4.2's mujoco_utils compares numpy ints
against pybind11 enums (model.jnt_type[i] == mjtJoint.mjJNT_FREE), which is
always False there: env construction fails and the mocap reset in
mocap_set_action / reset_mocap_welds would be silently skipped.
patch_gymnasium_robotics() swaps those enums for plain ints inside that module
when (and only when) the comparison is broken; with mujoco 3.x it does nothing.
"""

import argparse
import json
import math
import os
import types

import numpy as np
import mujoco
import gymnasium as gym
import gymnasium_robotics
import gymnasium_robotics.utils.mujoco_utils as _mu

FETCH_IDS = {
    "reach": "FetchReach-v4",
    "push": "FetchPush-v4",
    "pick-place": "FetchPickAndPlace-v4",
    "slide": "FetchSlide-v4",
}
CHEETAH_ID = "HalfCheetah-v5"
# The arm joints whose angles end each Fetch trace row (q_0..q_6), shoulder to wrist.
ARM_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint", "elbow_flex_joint",
              "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint"]
FETCH_STEPS = 50
FMT = "%.9g"


# ----------------------------------------------------------------------------
# compatibility patch
# ----------------------------------------------------------------------------
class _MujocoIntEnums:
    """Module proxy: mujoco, but mjtJoint / mjtEq members as plain ints."""

    def __init__(self):
        self.mjtJoint = types.SimpleNamespace(
            **{k: int(v) for k, v in mujoco.mjtJoint.__members__.items()})
        self.mjtEq = types.SimpleNamespace(
            **{k: int(v) for k, v in mujoco.mjtEq.__members__.items()})

    def __getattr__(self, k):
        return getattr(mujoco, k)


def patch_gymnasium_robotics():
    if not (np.int32(2) == mujoco.mjtJoint.mjJNT_SLIDE):
        _mu.mujoco = _MujocoIntEnums()


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------
def name_of(m, objtype, i):
    return mujoco.mj_id2name(m, objtype, i)


def fl(x):
    return [float(v) for v in np.ravel(x)]


def write_csv(path, header, rows):
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(
                str(int(v)) if isinstance(v, (int, np.integer)) else FMT % v
                for v in r) + "\n")


class FetchRunner:
    """Wraps one Fetch env; steps the unwrapped env (no TimeLimit/checkers)."""

    def __init__(self, env_key):
        self.env_key = env_key
        self.gym_id = FETCH_IDS[env_key]
        self.env = gym.make(self.gym_id)
        self.u = self.env.unwrapped
        self.m, self.d = self.u.model, self.u.data

    def reset(self, seed, obj_xy=None, goal=None):
        self.env.reset(seed=seed)
        u = self.u
        if obj_xy is not None:
            q = _mu.get_joint_qpos(self.m, self.d, "object0:joint").copy()
            q[:2] = obj_xy
            _mu.set_joint_qpos(self.m, self.d, "object0:joint", q)
            _mu.set_joint_qvel(self.m, self.d, "object0:joint", np.zeros(6))
        if goal is not None:
            u.goal = np.array(goal, dtype=np.float64)
        mujoco.mj_forward(self.m, self.d)
        return u._get_obs()

    def actual_start(self):
        u = self.u
        obj = None
        if u.has_object:
            obj = fl(_mu.get_joint_qpos(self.m, self.d, "object0:joint")[:2])
        return obj, fl(u.goal)

    def row(self, t, o):
        ag, dg = o["achieved_goal"], o["desired_goal"]
        r = float(self.u.compute_reward(ag, dg, {}))
        s = int(self.u._is_success(ag, dg))
        q = [float(_mu.get_joint_qpos(self.m, self.d, f"robot0:{j}")[0]) for j in ARM_JOINTS]
        return [t] + fl(o["observation"]) + fl(ag) + fl(dg) + [r, s] + q

    def header(self):
        n = self.u._get_obs()["observation"].shape[0]
        return (["t"] + [f"obs_{i}" for i in range(n)]
                + [f"ag_{i}" for i in range(3)] + [f"dg_{i}" for i in range(3)]
                + ["reward", "success"] + [f"q_{i}" for i in range(len(ARM_JOINTS))])

    def step(self, a):
        o, _, _, _, _ = self.u.step(np.asarray(a, dtype=np.float64))
        return o


def contact_pairs(m, d):
    """Set of geom-name pairs currently in contact."""
    out = set()
    for i in range(d.ncon):
        c = d.contact[i]
        a = name_of(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom1) or f"#{c.geom1}"
        b = name_of(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom2) or f"#{c.geom2}"
        out.add(tuple(sorted((a, b))))
    return out


def run_fetch_trace(runner, seed, policy, steps=FETCH_STEPS, obj_xy=None,
                    goal=None, check_free=False):
    """Run policy(obs_dict, t) -> action closed loop. Returns dict."""
    o = runner.reset(seed, obj_xy, goal)
    obj, g = runner.actual_start()
    base = contact_pairs(runner.m, runner.d)
    rows = [runner.row(0, o)]
    acts = []
    new_contacts = set()
    for t in range(steps):
        a = np.clip(np.asarray(policy(o, t), dtype=np.float64), -1, 1)
        acts.append(a)
        o = runner.step(a)
        rows.append(runner.row(t + 1, o))
        if check_free:
            new_contacts |= contact_pairs(runner.m, runner.d) - base
    return dict(rows=rows, acts=acts, obj=obj, goal=g,
                success=bool(rows[-1][-1 - len(ARM_JOINTS)]), new_contacts=new_contacts)


# ----------------------------------------------------------------------------
# scripted experts (see README.md for the pseudocode; keep them identical)
# ----------------------------------------------------------------------------
class ExpertPick:
    GAIN = 10.0

    def __init__(self):
        self.phase = "above"
        self.n = 0  # steps spent in the current phase

    def _go(self, p):
        self.phase, self.n = p, 0

    def __call__(self, o, t):
        obs = o["observation"]
        grip, obj, goal = obs[0:3], obs[3:6], o["desired_goal"]
        if self.phase == "above":
            target = obj + np.array([0, 0, 0.1])
            if (np.linalg.norm(grip[:2] - obj[:2]) < 0.01
                    and abs(grip[2] - target[2]) < 0.02):
                self._go("descend")
        if self.phase == "descend":
            if np.linalg.norm(grip - obj) < 0.01 or self.n >= 15:
                self._go("close")
        if self.phase == "close" and self.n >= 5:
            self._go("carry")

        if self.phase == "above":
            target, g = obj + np.array([0, 0, 0.1]), 1.0
        elif self.phase == "descend":
            target, g = obj, 1.0
        elif self.phase == "close":
            target, g = obj, -1.0
        else:
            target, g = goal, -1.0
        self.n += 1
        a = np.zeros(4)
        a[:3] = np.clip(self.GAIN * (target - grip), -1, 1)
        a[3] = g
        return a


class SweepAcross:
    """Lower the (closed) fingers 8 cm beside the block, on its -y side, then sweep +y across it."""
    GAIN = 10.0

    def __call__(self, o, t):
        obs = o["observation"]
        grip, obj = obs[0:3], obs[3:6]
        a = np.zeros(4)
        if t < 20:
            target = obj + np.array([0.0, -0.08, 0.0])
            if t < 8:
                target[2] = obj[2] + 0.08
            a[:3] = np.clip(self.GAIN * (target - grip), -1, 1)
        else:
            a[1] = 0.5
        return a


class ExpertPush:
    GAIN = 10.0
    BACKOFF = 0.06     # pre-push point distance behind the block centre
    LIFT = 0.08        # travel height above the block centre
    CLEAR = 0.05       # must be this high above the block centre to travel in xy
    XY_TOL = 0.01      # 'above' -> 'lower'
    Z_TOL = 0.01       # 'lower' -> 'push'
    PUSH_MAX = 0.6     # max |a_xy| while pushing
    PERP_GAIN = 2.0    # lateral correction toward the obj->goal line
    OFF_LINE = 0.03    # re-approach if gripper is this far off the line
    BEHIND = 0.01      # ... or no longer at least this far behind the block
    DONE = 0.015       # hold still once the block is this close to the goal
    REAPPROACH_MIN = 0.03  # never re-approach when the block is this close

    def __init__(self):
        self.phase = "above"
        self.dir = None

    def __call__(self, o, t):
        obs = o["observation"]
        grip, obj, goal = obs[0:3], obs[3:6], o["desired_goal"]
        to_goal = goal[:2] - obj[:2]
        dist = float(np.linalg.norm(to_goal))
        d = to_goal / max(dist, 1e-6)
        if self.dir is None:
            self.dir = d
        if self.phase == "push":
            rel = grip[:2] - obj[:2]
            along = float(rel @ d)
            perp = rel - along * d
            if dist > self.REAPPROACH_MIN and (np.linalg.norm(perp) > self.OFF_LINE
                                               or along > -self.BEHIND):
                self.phase = "above"
                self.dir = d
        pre = obj[:2] - self.BACKOFF * self.dir
        if self.phase == "above" and np.linalg.norm(grip[:2] - pre) < self.XY_TOL:
            self.phase = "lower"
        if self.phase == "lower" and abs(grip[2] - obj[2]) < self.Z_TOL:
            self.phase = "push"

        a = np.zeros(4)
        a[3] = -1.0
        if self.phase == "above":
            target = np.array([pre[0], pre[1], obj[2] + self.LIFT])
            if grip[2] < obj[2] + self.CLEAR:
                target[:2] = grip[:2]          # lift in place first
            a[:3] = np.clip(self.GAIN * (target - grip), -1, 1)
        elif self.phase == "lower":
            target = np.array([pre[0], pre[1], obj[2]])
            a[:3] = np.clip(self.GAIN * (target - grip), -1, 1)
        else:
            if dist < self.DONE:
                return a                        # hold: a = (0,0,0,-1)
            rel = grip[:2] - obj[:2]
            perp = rel - float(rel @ d) * d
            vxy = self.GAIN * (to_goal - self.PERP_GAIN * perp)
            n = float(np.linalg.norm(vxy))
            if n > self.PUSH_MAX:
                vxy *= self.PUSH_MAX / n
            a[:2] = vxy
            a[2] = np.clip(self.GAIN * (obj[2] - grip[2]), -1, 1)
        return a


def eval_expert(env_key, expert_cls, seeds):
    r = FetchRunner(env_key)
    ok = 0
    for s in seeds:
        ok += run_fetch_trace(r, s, expert_cls())["success"]
    return ok / len(seeds)


# ----------------------------------------------------------------------------
# free-space action programs
# ----------------------------------------------------------------------------
AXES = {"px": (0, 1), "mx": (0, -1), "py": (1, 1), "my": (1, -1),
        "pz": (2, 1), "mz": (2, -1)}


def const_program(axis, sign, mag, k, fingers):
    """k steps of the action, rest of the first half at zero, k steps of the
    opposite action, rest at zero (so the gripper returns home).  With
    fingers, a3 = +1 (open) for the first half and -1 (close) for the second."""

    def pol(o, t):
        a = np.zeros(4)
        if t < k:
            a[axis] = sign * mag
        elif 25 <= t < 25 + k:
            a[axis] = -sign * mag
        if fingers:
            a[3] = 1.0 if t < 25 else -1.0
        return a
    return pol


def const_steps(axis, sign, mag):
    # keep the nominal excursion (0.05*mag*k) ~<= 0.40 m in x/y, up,
    # and small going down (the table is ~0.1 m below the fingertips)
    if axis == 2 and sign < 0:
        return int(round(3 / mag))
    return int(round(8 / mag))


def sine_program(fingers):
    def pol(o, t):
        w = 2 * math.pi * t / 25.0
        a = np.array([0.6 * math.sin(w), 0.6 * math.sin(w),
                      0.3 * math.sin(2 * math.pi * t / 50.0), 0.0])
        if fingers:
            a[3] = math.sin(2 * math.pi * t / 20.0)
        return a
    return pol


def edge_program(sx, sy, high):
    """Out toward a corner of the goal range until the arm's reach stops the gripper: high (up and
    out, where pick-and-place goals in the air lie) or low (out over the table at block height, where
    the pushes end), then still. sx, sy = +-1 pick the corner; toward the robot (sx = -1) the goal range
    ends sooner and the arm would meet the torso, so x moves a third as far."""
    ax = sx if sx > 0 else -0.35

    def pol(o, t):
        if high:
            a = [0.6 * ax, 0.6 * sy, 1.0] if t < 12 else [0.3 * ax, 0.3 * sy, 0.3] if t < 32 else [0, 0, 0]
        else:
            a = [ax, 0.5 * sy, -0.25] if t < 10 else [0.5 * ax, 0.3 * sy, 0.0] if t < 30 else [0, 0, 0]
        return np.array(a + [0.0])
    return pol


def smooth_random_actions(seed, steps=FETCH_STEPS, fingers=True):
    rng = np.random.default_rng(seed)
    a = np.zeros(4)
    out = []
    # nominal excursion (~0.65*0.05*a per step): keep the fingers off the
    # table (z >= -0.04) and the arm away from its own body (|x|,|y| <= 0.12)
    pn = np.zeros(3)
    lo, hi = np.array([-0.12, -0.12, -0.04]), np.array([0.12, 0.12, 0.12])
    for _ in range(steps):
        a = 0.8 * a + 0.35 * rng.standard_normal(4)
        a = np.clip(a, -1, 1)
        for i in range(3):
            if not lo[i] <= pn[i] + 0.0325 * a[i] <= hi[i]:
                a[i] = -a[i]
        pn += 0.0325 * a[:3]
        b = a.copy()
        if not fingers:
            b[3] = 0.0
        out.append(b)
    return out


def replay(actions):
    return lambda o, t: actions[t]


# ----------------------------------------------------------------------------
# facts
# ----------------------------------------------------------------------------
def model_tables(m, d, body_filter=None):
    B, J, G = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM
    bodies = []
    for i in range(m.nbody):
        n = name_of(m, B, i)
        if body_filter and not body_filter(n):
            continue
        bodies.append(dict(
            name=n, id=i, parent=name_of(m, B, int(m.body_parentid[i])),
            pos=fl(m.body_pos[i]), quat=fl(m.body_quat[i]),
            xpos=fl(d.xpos[i]), xquat=fl(d.xquat[i]),
            mass=float(m.body_mass[i]), inertia=fl(m.body_inertia[i]),
            ipos=fl(m.body_ipos[i]), iquat=fl(m.body_iquat[i]),
            mocap=int(m.body_mocapid[i]) >= 0))
    joints = []
    for i in range(m.njnt):
        n = name_of(m, J, i)
        qa, da = int(m.jnt_qposadr[i]), int(m.jnt_dofadr[i])
        nq = {0: 7, 1: 4}.get(int(m.jnt_type[i]), 1)
        nv = {0: 6, 1: 3}.get(int(m.jnt_type[i]), 1)
        joints.append(dict(
            name=n, type=int(m.jnt_type[i]),
            body=name_of(m, B, int(m.jnt_bodyid[i])),
            axis=fl(m.jnt_axis[i]), pos=fl(m.jnt_pos[i]),
            limited=bool(m.jnt_limited[i]), range=fl(m.jnt_range[i]),
            stiffness=float(m.jnt_stiffness[i]),
            damping=fl(m.dof_damping[da:da + nv]),
            armature=fl(m.dof_armature[da:da + nv]),
            frictionloss=fl(m.dof_frictionloss[da:da + nv]),
            qpos=fl(d.qpos[qa:qa + nq]), qvel=fl(d.qvel[da:da + nv]),
            qpos0=fl(m.qpos0[qa:qa + nq])))
    geoms = []
    for i in range(m.ngeom):
        geoms.append(dict(
            name=name_of(m, G, i), id=i, type=int(m.geom_type[i]),
            size=fl(m.geom_size[i]), body=name_of(m, B, int(m.geom_bodyid[i])),
            pos=fl(m.geom_pos[i]), quat=fl(m.geom_quat[i]),
            xpos=fl(d.geom_xpos[i]), xmat=fl(d.geom_xmat[i]),
            friction=fl(m.geom_friction[i]), condim=int(m.geom_condim[i]),
            contype=int(m.geom_contype[i]), conaffinity=int(m.geom_conaffinity[i]),
            solref=fl(m.geom_solref[i]), solimp=fl(m.geom_solimp[i]),
            margin=float(m.geom_margin[i]), gap=float(m.geom_gap[i]),
            solmix=float(m.geom_solmix[i]), priority=int(m.geom_priority[i])))
    acts = []
    for i in range(m.nu):
        acts.append(dict(
            name=name_of(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i),
            joint=name_of(m, J, int(m.actuator_trnid[i, 0])),
            gear=fl(m.actuator_gear[i]), ctrlrange=fl(m.actuator_ctrlrange[i]),
            ctrllimited=bool(m.actuator_ctrllimited[i]),
            forcerange=fl(m.actuator_forcerange[i]),
            forcelimited=bool(m.actuator_forcelimited[i]),
            gaintype=int(m.actuator_gaintype[i]), gainprm=fl(m.actuator_gainprm[i][:3]),
            biastype=int(m.actuator_biastype[i]), biasprm=fl(m.actuator_biasprm[i][:3])))
    eqs = []
    for i in range(m.neq):
        eqs.append(dict(
            name=name_of(m, mujoco.mjtObj.mjOBJ_EQUALITY, i), type=int(m.eq_type[i]),
            obj1=name_of(m, B, int(m.eq_obj1id[i])), obj2=name_of(m, B, int(m.eq_obj2id[i])),
            solref=fl(m.eq_solref[i]), solimp=fl(m.eq_solimp[i]), data=fl(m.eq_data[i])))
    o = m.opt
    opt = dict(timestep=float(o.timestep), gravity=fl(o.gravity),
               integrator=int(o.integrator), cone=int(o.cone), solver=int(o.solver),
               jacobian=int(o.jacobian), iterations=int(o.iterations),
               tolerance=float(o.tolerance), noslip_iterations=int(o.noslip_iterations),
               impratio=float(o.impratio), o_margin=float(o.o_margin),
               disableflags=int(o.disableflags), enableflags=int(o.enableflags))
    return bodies, joints, geoms, acts, eqs, opt


def fetch_facts(env_key, seed=0):
    r = FetchRunner(env_key)
    r.reset(seed)
    m, d, u = r.m, r.d, r.u
    bodies, joints, geoms, acts, eqs, opt = model_tables(m, d)
    sel = lambda n: n and (n.startswith("robot0:") or n in ("table0", "object0"))
    world = {b["name"]: dict(xpos=b["xpos"], xquat=b["xquat"]) for b in bodies if sel(b["name"])}
    fingers = [dict(name=g["name"], xpos=g["xpos"], xmat=g["xmat"], size=g["size"])
               for g in geoms if g["name"] and "finger" in g["name"]]
    obj0 = None
    if u.has_object:
        obj0 = fl(_mu.get_site_xpos(m, d, "object0"))
    # mocap after one zero-action step (the env resets the mocap to the body)
    mocap_reset = dict(pos=fl(d.mocap_pos), quat=fl(d.mocap_quat))
    r.step(np.zeros(4))
    mocap_step = dict(pos=fl(d.mocap_pos), quat=fl(d.mocap_quat))
    return dict(
        gym_id=r.gym_id, seed=seed, timestep=float(m.opt.timestep),
        n_substeps=int(u.n_substeps), dt_env=float(m.opt.timestep * u.n_substeps),
        distance_threshold=float(u.distance_threshold),
        block_gripper=bool(u.block_gripper), has_object=bool(u.has_object),
        target_in_the_air=bool(u.target_in_the_air), target_offset=fl(u.target_offset),
        obj_range=float(u.obj_range), target_range=float(u.target_range),
        gripper_extra_height=float(u.gripper_extra_height),
        initial_gripper_xpos=fl(u.initial_gripper_xpos),
        grip_site_after_reset=fl(_mu.get_site_xpos(m, d, "robot0:grip")),
        initial_object_pos=obj0,
        height_offset=float(u.height_offset) if u.has_object else None,
        world_pose=world, finger_geoms=fingers,
        mocap_after_reset=mocap_reset, mocap_after_one_zero_step=mocap_step,
        joint_qpos={j["name"]: j["qpos"] for j in joints if j["name"]},
        option=opt, bodies=bodies, joints=joints, geoms=geoms,
        actuators=acts, equalities=eqs)


def load_actor(path):
    """The deterministic policy of a safetensors file's `actor.l*` layers (docs/checkpoint-format.md):
    ReLU between layers, tanh at the output; max_action 1."""
    from safetensors.numpy import load_file
    t = load_file(path)
    layers = []
    while f"actor.l{len(layers) + 1}.weight" in t:
        k = len(layers) + 1
        layers.append((t[f"actor.l{k}.weight"].astype(np.float64), t[f"actor.l{k}.bias"].astype(np.float64)))

    def act(o):
        x = np.asarray(o, dtype=np.float32).astype(np.float64)
        for i, (w, b) in enumerate(layers):
            x = w @ x + b
            x = np.maximum(x, 0) if i + 1 < len(layers) else np.tanh(x)
        return x
    return act


def cheetah_env():
    return gym.make(CHEETAH_ID, reset_noise_scale=0.0)


def cheetah_facts():
    env = cheetah_env()
    u = env.unwrapped
    env.reset(seed=0)
    m, d = u.model, u.data
    bodies, joints, geoms, acts, eqs, opt = model_tables(m, d)
    for _ in range(100):
        u.step(np.zeros(6))
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    return dict(
        gym_id=CHEETAH_ID, reset_noise_scale=0.0, timestep=float(m.opt.timestep),
        frame_skip=int(u.frame_skip), dt_env=float(u.dt),
        forward_reward_weight=float(u._forward_reward_weight),
        ctrl_cost_weight=float(u._ctrl_cost_weight),
        init_qpos=fl(u.init_qpos), init_qvel=fl(u.init_qvel),
        option=opt, bodies=bodies, joints=joints, geoms=geoms, actuators=acts,
        after_100_zero_steps=dict(
            qpos=fl(d.qpos), torso_xpos=fl(d.xpos[torso]),
            torso_height=float(d.xpos[torso][2]), rootz_qpos=float(d.qpos[1]),
            torso_pitch=float(d.qpos[2]), x=float(d.qpos[0])))


# ----------------------------------------------------------------------------
# main
# ----------------------------------------------------------------------------
def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="tests/data/mujoco")
    ap.add_argument("--eval-seeds", type=int, default=200)
    ap.add_argument("--cheetah-actor", default="tests/data/mujoco/cheetah_actor.safetensors",
                    help="the TD3 actor (actor.l*.weight/bias, docs/checkpoint-format.md) that drives cheetah_policy_run")
    args = ap.parse_args()
    patch_gymnasium_robotics()
    gym.register_envs(gymnasium_robotics)
    os.makedirs(args.out, exist_ok=True)
    manifest = []
    summary = {}

    def save_fetch(name, runner, res, kind, desc, env_key):
        write_csv(os.path.join(args.out, f"{name}.actions.csv"),
                  ["a0", "a1", "a2", "a3"], res["acts"])
        write_csv(os.path.join(args.out, f"{name}.trace.csv"),
                  runner.header(), res["rows"])
        manifest.append(dict(
            name=name, env=env_key, gym_id=runner.gym_id, object=res["obj"],
            goal=res["goal"], steps=len(res["acts"]), kind=kind,
            description=desc, success=res["success"],
            new_contacts=sorted(map(list, res["new_contacts"]))))
        summary[name] = res["success"]
        if res["new_contacts"]:
            print(f"  WARNING {name}: new contacts {sorted(res['new_contacts'])}")

    # 1. free-space motions ------------------------------------------------
    for env_key, tag, fingers in (("reach", "reach", False), ("pick-place", "pp", True)):
        r = FetchRunner(env_key)
        # object parked diagonally, off every path of the free programs
        obj = None
        if env_key == "pick-place":
            obj = [float(r.u.initial_gripper_xpos[0] + 0.13),
                   float(r.u.initial_gripper_xpos[1] - 0.13)]
        for ax, (axis, sign) in AXES.items():
            for mag, mtag in ((1.0, "1"), (0.5, "05")):
                k = const_steps(axis, sign, mag)
                name = f"free_{tag}_{ax}{mtag}"
                res = run_fetch_trace(r, 0, const_program(axis, sign, mag, k, fingers),
                                      obj_xy=obj, check_free=True)
                desc = (f"a[{axis}]={sign * mag:+g} for steps 0..{k - 1}, "
                        f"{-sign * mag:+g} for steps 25..{25 + k - 1}, else 0")
                if fingers:
                    desc += "; a3=+1 (open) steps 0..24, -1 (close) steps 25..49"
                save_fetch(name, r, res, "free", desc, env_key)
        res = run_fetch_trace(r, 0, sine_program(fingers), obj_xy=obj, check_free=True)
        desc = "a0=a1=0.6*sin(2pi t/25), a2=0.3*sin(2pi t/50)"
        if fingers:
            desc += ", a3=sin(2pi t/20)"
        save_fetch(f"free_{tag}_sine", r, res, "free", desc, env_key)
        acts = smooth_random_actions(1234, fingers=fingers)
        res = run_fetch_trace(r, 0, replay(acts), obj_xy=obj, check_free=True)
        save_fetch(f"free_{tag}_random", r, res, "free",
                   "seeded smooth random (AR(1) 0.8, numpy default_rng(1234))", env_key)

    # 1b. out to the arm's reach --------------------------------------------
    r = FetchRunner("pick-place")
    obj = [float(r.u.initial_gripper_xpos[0] + 0.13), float(r.u.initial_gripper_xpos[1] - 0.13)]
    for high, htag in ((True, "high"), (False, "low")):
        for sx, xtag in ((1, "px"), (-1, "mx")):
            for sy, ytag in ((1, "py"), (-1, "my")):
                res = run_fetch_trace(r, 0, edge_program(sx, sy, high), obj_xy=obj, check_free=True)
                desc = (f"toward the {htag} {xtag}{ytag} corner of the goal range until the reach stops "
                        f"the gripper (record.py edge_program), fingers still")
                save_fetch(f"free_edge_{htag}_{xtag}{ytag}", r, res, "free-edge", desc, "pick-place")
    # 1c. the arm's own limits: its body, the table, full stretch, a sweep across the block ----------
    # Programs that take the arm where the single-body model has no arm to stop it (kind "arm").
    r = FetchRunner("pick-place")
    parked = [float(r.u.initial_gripper_xpos[0] + 0.13), float(r.u.initial_gripper_xpos[1] + 0.13)]
    for name, action, desc in (
            ("arm_fold_back", [-1, 0, 0, 0], "a=(-1,0,0,0): back toward the robot until the arm folds against it"),
            ("arm_press_table", [0, 0, -1, -1], "a=(0,0,-1,-1): fingers closed, pressed down into the table"),
            ("arm_stretch_low", [1, 0, -0.5, 0], "a=(1,0,-0.5,0): out and down to full stretch"),
            ("arm_stretch_high", [1, 0, 0.5, 0], "a=(1,0,0.5,0): out and up to full stretch"),
            ("arm_stretch_left", [0.3, 1, 0, 0], "a=(0.3,1,0,0): out to the left to full stretch"),
            ("arm_stretch_right", [0.3, -1, 0, 0], "a=(0.3,-1,0,0): out to the right to full stretch")):
        res = run_fetch_trace(r, 0, lambda o, t, a=action: np.array(a, dtype=np.float64), obj_xy=parked,
                              check_free=True)
        save_fetch(name, r, res, "arm", desc + ", 50 steps, block parked at " + str(parked), "pick-place")
    r = FetchRunner("push")
    for s in range(2):
        res = run_fetch_trace(r, s, SweepAcross())
        save_fetch(f"arm_sweep_{s}", r, res, "arm-sweep",
                   f"SweepAcross: the closed fingers lowered beside the block and swept across it, seed {s}",
                   "push")
    # 2. pushes -------------------------------------------------------------
    r = FetchRunner("push")
    for s in range(6):
        res = run_fetch_trace(r, s, ExpertPush())
        save_fetch(f"push_{s}", r, res, "push",
                   f"EXPERT_PUSH closed loop, reset seed {s}", "push")
    # 3. pick and place -----------------------------------------------------
    r = FetchRunner("pick-place")
    for s in range(10):
        res = run_fetch_trace(r, s, ExpertPick())
        save_fetch(f"pick_{s}", r, res, "pick-place",
                   f"EXPERT_PICK closed loop, reset seed {s}", "pick-place")
    # 3a. pick and place to goals high in the air -------------------------------
    # Where policies trained on the simulated arm and MuJoCo disagree most (docs/physics.md): the block
    # held near the arm's upper reach. Each seed's own goal, raised to 0.30-0.45 m above the table.
    r = FetchRunner("pick-place")
    for s, height in enumerate((0.30, 0.35, 0.40, 0.45)):
        r.reset(s)
        _, goal = r.actual_start()
        goal = [goal[0], goal[1], float(r.u.height_offset + height)]
        res = run_fetch_trace(r, s, ExpertPick(), goal=goal)
        save_fetch(f"pick_high_{s}", r, res, "pick-high",
                   f"EXPERT_PICK closed loop, reset seed {s}, its goal raised to {height:.2f} m above the table",
                   "pick-place")
    # 3b. the experts' paths without the block --------------------------------
    # The free programs above stay near the reset pose; the tasks grasp and push near the table, where
    # the arm is folded differently. These replay the recorded push and pick actions open loop with the
    # block parked in a table corner, so the gripper moves along the task paths touching nothing.
    corners = [(1.10, 0.45), (1.10, 1.05), (1.50, 0.45), (1.50, 1.05)]
    for env_key, source, n in (("push", "push", 6), ("pick-place", "pick", 10)):
        r = FetchRunner(env_key)
        for s in range(n):
            acts = np.loadtxt(os.path.join(args.out, f"{source}_{s}.actions.csv"),
                              delimiter=",", skiprows=1)
            for corner in corners:
                res = run_fetch_trace(r, s, replay(acts), obj_xy=list(corner), check_free=True)
                if not any("object0" in g for pair in res["new_contacts"] for g in pair):
                    break
            save_fetch(f"free_path_{source}_{s}", r, res, "free-path", env_key=env_key,
                       desc=f"the actions of {source}_{s} open loop, reset seed {s}, "
                            f"block parked at {corner}")
    # 4. slide --------------------------------------------------------------
    r = FetchRunner("slide")
    for s in range(2):
        res = run_fetch_trace(r, s, ExpertPush())
        save_fetch(f"slide_{s}", r, res, "slide",
                   f"EXPERT_PUSH pushing the puck, reset seed {s}", "slide")

    # 5. cheetah ------------------------------------------------------------
    env = cheetah_env()
    u = env.unwrapped
    dt = float(u.dt)

    def cheetah(name, kind, steps, policy, desc, start=None):
        env.reset(seed=0)
        if start is not None:
            u.set_state(np.asarray(start[0], dtype=np.float64), np.asarray(start[1], dtype=np.float64))
        o = u._get_obs()
        rows = [[0] + fl(o) + [0.0, float(u.data.qpos[0])]]
        acts = []
        for t in range(steps):
            a = np.clip(np.asarray(policy(t, o), dtype=np.float64), -1, 1)
            acts.append(a)
            o, rew, term, trunc, info = u.step(a)
            rows.append([t + 1] + fl(o) + [float(rew), float(u.data.qpos[0])])
        write_csv(os.path.join(args.out, f"{name}.actions.csv"),
                  [f"a{i}" for i in range(6)], acts)
        write_csv(os.path.join(args.out, f"{name}.trace.csv"),
                  ["t"] + [f"obs_{i}" for i in range(17)] + ["reward", "x"], rows)
        manifest.append(dict(name=name, env="half-cheetah", gym_id=CHEETAH_ID,
                             object=None, goal=None, steps=steps, kind=kind,
                             description=desc))
        print(f"  {name}: final x {rows[-1][-1]:.3f}")

    def gait(f, amp, ph):
        return lambda t: amp * np.sin(2 * np.pi * t * dt * f + np.array(ph))

    pa = [0, 0.5 * np.pi, np.pi, np.pi, 1.5 * np.pi, 0]
    pb = [0, np.pi, 0.25 * np.pi, 1.25 * np.pi, 0.5 * np.pi, 1.5 * np.pi]
    rng = np.random.default_rng(7)
    rnd = rng.uniform(-1, 1, size=(100, 6))
    cheetah("cheetah_stand", "stand", 100, lambda t, o: np.zeros(6),
            "zero action, reset_noise_scale=0")
    cheetah("cheetah_gait_a", "gait", 300, lambda t, o: gait(2.0, 1.0, pa)(t),
            "a[j]=sin(2pi*t*0.05*2.0+phase_j), phases (0,.5pi,pi,pi,1.5pi,0), t=step index")
    cheetah("cheetah_gait_b", "gait", 300, lambda t, o: gait(1.5, 0.7, pb)(t),
            "a[j]=0.7*sin(2pi*t*0.05*1.5+phase_j), phases (0,pi,.25pi,1.25pi,.5pi,1.5pi)")
    cheetah("cheetah_random", "gait", 100, lambda t, o: rnd[t],
            "uniform random actions in [-1,1], numpy default_rng(7).uniform(-1,1,(100,6))")
    actor = load_actor(args.cheetah_actor)
    cheetah("cheetah_policy_run", "gait", 300, lambda t, o: actor(o),
            f"closed loop: the TD3 actor in {os.path.basename(args.cheetah_actor)} (trained by agent half-cheetah "
            "--seed 0 on the planar MuJoCo-style solve), noise-free, from init_qpos")
    cheetah("cheetah_flip", "flip", 100, lambda t, o: np.zeros(6),
            "zero action from rootz +0.3 m, pitched rooty 2.5 rad and turning at 3 rad/s: lands on its back",
            start=([0, 0.3, 2.5, 0, 0, 0, 0, 0, 0], [0, 0, 3.0, 0, 0, 0, 0, 0, 0]))
    cheetah("cheetah_fall", "fall", 60, lambda t, o: np.zeros(6),
            "zero action, dropped from rootz +1.0 m (torso origin 1.7 m up) at rest",
            start=([0, 1.0, 0, 0, 0, 0, 0, 0, 0], [0] * 9))
    cheetah("cheetah_load", "stand", 100, lambda t, o: np.array([0.5, -0.5, 0.5, -0.5, 0.5, -0.5]),
            "constant action (0.5, -0.5, 0.5, -0.5, 0.5, -0.5): a crouched standstill, the legs pressing on the floor")

    # facts -----------------------------------------------------------------
    seeds = list(range(args.eval_seeds))
    facts = dict(
        generator="tools/mujoco_traces/record.py",
        versions=dict(mujoco=mujoco.__version__, gymnasium=gym.__version__,
                      gymnasium_robotics=gymnasium_robotics.__version__,
                      numpy=np.__version__),
        fetch={k: fetch_facts(k) for k in FETCH_IDS},
        half_cheetah=cheetah_facts(),
        expert_pick_place_success=eval_expert("pick-place", ExpertPick, seeds),
        expert_push_success=eval_expert("push", ExpertPush, seeds),
        expert_eval_seeds=[0, args.eval_seeds - 1],
    )
    with open(os.path.join(args.out, "facts.json"), "w") as f:
        json.dump(facts, f, indent=1)
    with open(os.path.join(args.out, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
    print("trace successes:", {k: int(v) for k, v in summary.items()
                               if not k.startswith("free")})
    print("expert_pick_place_success", facts["expert_pick_place_success"])
    print("expert_push_success", facts["expert_push_success"])


if __name__ == "__main__":
    main()
