"""Fit the gripper-weld model of `sim/src/fetch.rs` to MuJoCo's free-space traces.

The Rust simulator replaces MuJoCo's mocap weld and 7-joint arm with one spring-damper on the gripper,
integrated implicitly in 4 substeps per 40 ms action:

    accel = k * (target - x) - c * (v - v_drift(x)),   target = x_at_step_start + 0.05 * action[:3]
    v_drift(x) = W @ [dx, dy, dz, dx^2, dz^2],           d = x - reset grip position

`v_drift` is the arm's gravity-induced drift under a mocap that is reset onto the gripper every step
(MuJoCo's `mocap_set_action`): nearly zero at the reset pose, a few mm per step with the arm stretched or
folded. This script reproduces the Rust integration exactly and least-squares fits k, c and W to every
`free_*` trace in tests/data/mujoco. Run: .venv/bin/pip install scipy && .venv/bin/python fit_weld.py
"""
import csv
import json
import pathlib

import numpy as np
from scipy.optimize import least_squares

DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data" / "mujoco"
SUBSTEPS = 4
CONTROL_DT = 0.04


def features(d):
    return np.array([d[0], d[1], d[2], d[0] * d[0], d[2] * d[2]])


def simulate(params, actions, start, reset_pos):
    k, c = params[0], params[1]
    weights = params[2:].reshape(3, 5)
    h = CONTROL_DT / SUBSTEPS
    x, v = start.copy(), np.zeros(3)
    out = [x.copy()]
    for a in actions:
        target = x + 0.05 * np.clip(a[:3], -1, 1)
        for _ in range(SUBSTEPS):
            v_drift = weights @ features(x - reset_pos)
            v = (v + h * k * (target - x) + h * c * v_drift) / (1 + h * c + h * h * k)
            x = x + h * v
        out.append(x.copy())
    return np.array(out)


def main():
    cases = []
    for entry in json.loads((DATA / "manifest.json").read_text()):
        if entry["kind"] != "free":
            continue
        actions = np.loadtxt(DATA / f"{entry['name']}.actions.csv", delimiter=",", skiprows=1)
        rows = list(csv.DictReader(open(DATA / f"{entry['name']}.trace.csv")))
        positions = np.array([[float(r[f"obs_{i}"]) for i in range(3)] for r in rows])
        cases.append((actions, positions))

    def residuals(p):
        return np.concatenate([(simulate(p, a, x[0], x[0]) - x).ravel() for a, x in cases])

    p0 = np.array([2785.0, 99.6] + [0.0] * 15)
    fit = least_squares(residuals, p0, x_scale=np.array([1000.0, 30.0] + [0.1] * 15))
    errors = np.concatenate([np.linalg.norm(simulate(fit.x, a, x[0], x[0]) - x, axis=1)[1:] for a, x in cases])
    print(f"weld_stiffness: {fit.x[0]:.1f}")
    print(f"weld_damping: {fit.x[1]:.2f}")
    print("drift_weights:", np.array2string(fit.x[2:].reshape(3, 5), precision=6, separator=", "))
    print(f"free-space error mean {errors.mean() * 1000:.1f} mm, max {errors.max() * 1000:.1f} mm")


if __name__ == "__main__":
    main()
