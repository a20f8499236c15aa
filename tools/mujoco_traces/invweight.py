"""Print the constants of MuJoCo's compiled Fetch model that the simulated arm's constraint solve uses
(sim/src/fetch_robot/constraint.rs): body_invweight0 of gripper_link (the weld's diagApprox, translation and
rotation) and dof_invweight0 of the arm and finger joints (the joint limits' diagApprox), computed by
MuJoCo's mj_setConst at qpos0.

    /work/venv/bin/python tools/mujoco_traces/invweight.py
"""

import gymnasium as gym
import gymnasium_robotics
import mujoco

from record import ARM_JOINTS

gym.register_envs(gymnasium_robotics)
JOINTS = ARM_JOINTS + ["r_gripper_finger_joint", "l_gripper_finger_joint"]

model = gym.make("FetchPickAndPlace-v4").unwrapped.model
body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0:gripper_link")
print("gripper_link body_invweight0:", [float(x) for x in model.body_invweight0[body]])
for name in JOINTS:
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "robot0:" + name)
    print(f"{name} dof_invweight0: {model.dof_invweight0[model.jnt_dofadr[joint]]:.8f}")
