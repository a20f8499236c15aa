#!/usr/bin/env python3
"""Write the convex hulls MuJoCo collides the Fetch robot's links with, as OBJ vertex lists.

MuJoCo collides a mesh geom with the convex hull of its vertices. This reads gymnasium-robotics'
compiled FetchPickAndPlace-v4 model, takes each robot mesh geom's vertices, moves them into the
geom's body frame (the URDF link frame), keeps the vertices of their convex hull and writes
robots/meshes/<link>.obj (vertices only: a hull needs no faces). The URDF's <collision> elements
name these files.

    .venv/bin/python tools/mujoco_traces/fetch_hulls.py [--out robots/meshes]
"""
import argparse
import os

import gymnasium as gym
import gymnasium_robotics  # noqa: F401  (registers the Fetch envs)
import mujoco
import numpy as np
from scipy.spatial import ConvexHull


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="robots/meshes")
    args = ap.parse_args()
    env = gym.make("FetchPickAndPlace-v4")
    m = env.unwrapped.model
    os.makedirs(args.out, exist_ok=True)
    for g in range(m.ngeom):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g])
        mesh = m.geom_dataid[g]
        start, count = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        verts = np.array(m.mesh_vert[start:start + count], dtype=np.float64)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.geom_quat[g])
        in_body = verts @ rot.reshape(3, 3).T + m.geom_pos[g]
        hull = in_body[ConvexHull(in_body).vertices]
        link = body.removeprefix("robot0:")
        path = os.path.join(args.out, f"{link}.obj")
        with open(path, "w") as f:
            f.write(f"# {link}: convex hull of MuJoCo's collision mesh {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_MESH, mesh)}\n")
            f.write("# in the link frame (m), from gymnasium-robotics 1.4.2 / MuJoCo 3.3.7; tools/mujoco_traces/fetch_hulls.py\n")
            for v in hull:
                f.write("v %.6f %.6f %.6f\n" % tuple(v))
        print(f"{link}: {count} vertices, hull {len(hull)}")


if __name__ == "__main__":
    main()
