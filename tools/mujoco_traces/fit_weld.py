"""Fit the gripper model of `sim/src/fetch.rs` (`FetchPhysics`) to MuJoCo's free-space traces.

The Rust simulator replaces MuJoCo's mocap weld and 7-joint arm with one rotation-locked gripper body.
Per 40 ms action, `target = x_at_step_start + 0.05 * action[:3]`, and in each of 4 substeps of h = 10 ms:

    v <- (v + h k (target - x) + h c v_drift) / (1 + h c + h^2 k)      implicit weld spring-damper
    v_drift = W @ [dx, dy, dz, dx^2, dz^2] + recoil                     d = x - reset grip position
    v <- v - max(v.n - (L - dist) / h, 0) n                              the arm's reach
    x <- x + h v
    recoil <- lam recoil - (1 - lam) tau (G @ v),  lam = exp(-h / tau),  tau = exp(log_tau + log_tau_dx * dx)

* `W` is the arm's gravity drift at a pose (mocap reset onto the gripper every step).
* `recoil` is the arm's memory of its own motion: MuJoCo's arm lags a fast move and then creeps back for
  up to a second (slower when stretched), which a drift that depends on the pose alone cannot show.
* The reach: MuJoCo's gripper stops where the elbow is straight. `dist` is the distance from the
  circle that the shoulder-lift joint draws around the shoulder-pan axis (centre and radius from the
  URDF) to the point `x + (radial_offset outward, up_offset up)`, `n` its outward direction, and `L` the
  fitted reach; the point and `L` are fitted because MuJoCo's soft weld lets the gripper tilt there.

This script reproduces the Rust integration exactly and least-squares fits every parameter to the
`free` and `free-path` traces in tests/data/mujoco, leaving out traces in which MuJoCo's arm touched
something (`new_contacts`: the arm's links against the head in one pick path; the gripper model has no
arm to collide). Run: .venv/bin/pip install -r tools/mujoco_traces/requirements.txt scipy &&
.venv/bin/python tools/mujoco_traces/fit_weld.py [--free-only] [--no-reach] [--hold-out A,B,...]. It prints
the `FetchPhysics` fields and the errors per group of traces.
"""
import argparse
import csv
import json
import pathlib

import numpy as np
from scipy.optimize import least_squares

DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data" / "mujoco"
SUBSTEPS = 4
CONTROL_DT = 0.04
H = CONTROL_DT / SUBSTEPS
# The shoulder-lift joint's circle around the shoulder-pan axis, from robots/urdf/fetch.urdf at the
# reset torso height (checked against sim::arm by a Rust test).
SHOULDER_PAN_XY = np.array([0.7245, 0.7441])
SHOULDER_LIFT_RADIUS = 0.117
SHOULDER_LIFT_Z = 0.78726


def unpack(p):
    return dict(k=p[0], c=p[1], W=p[2:17].reshape(3, 5), G=p[17:26].reshape(3, 3),
                log_tau=p[26:29], log_tau_dx=p[29:32], L=p[32], radial=p[33], up=p[34])


def simulate(p, actions, start, reach=True):
    """All traces at once: actions (n, T, 4), start (n, 3) -> positions (n, T + 1, 3)."""
    q = unpack(p)
    x, v, recoil = start.copy(), np.zeros_like(start), np.zeros_like(start)
    out = [x.copy()]
    for t in range(actions.shape[1]):
        target = x + 0.05 * np.clip(actions[:, t, :3], -1, 1)
        for _ in range(SUBSTEPS):
            d = x - start
            features = np.stack([d[:, 0], d[:, 1], d[:, 2], d[:, 0] ** 2, d[:, 2] ** 2], axis=1)
            v_drift = features @ q["W"].T + recoil
            v = (v + H * q["k"] * (target - x) + H * q["c"] * v_drift) / (1 + H * q["c"] + H * H * q["k"])
            radial = x[:, :2] - SHOULDER_PAN_XY
            rho = np.linalg.norm(radial, axis=1)
            out_r = rho + q["radial"] - SHOULDER_LIFT_RADIUS
            out_z = x[:, 2] + q["up"] - SHOULDER_LIFT_Z
            dist = np.sqrt(out_r ** 2 + out_z ** 2)
            n = np.concatenate([radial / rho[:, None] * (out_r / dist)[:, None], (out_z / dist)[:, None]], axis=1)
            excess = np.maximum((v * n).sum(axis=1) - (q["L"] - dist) / H, 0.0)
            if reach:
                v = v - excess[:, None] * n
            x = x + H * v
            tau = np.exp(q["log_tau"][None, :] + q["log_tau_dx"][None, :] * d[:, 0:1])
            lam = np.exp(-H / tau)
            recoil = lam * recoil - (1 - lam) * tau * (v @ q["G"].T)
        out.append(x.copy())
    return np.stack(out, axis=1)


def load():
    cases = []
    for entry in json.loads((DATA / "manifest.json").read_text()):
        if entry["kind"] not in ("free", "free-path"):
            continue
        actions = np.loadtxt(DATA / f"{entry['name']}.actions.csv", delimiter=",", skiprows=1)
        rows = list(csv.DictReader(open(DATA / f"{entry['name']}.trace.csv")))
        positions = np.array([[float(r[f"obs_{i}"]) for i in range(3)] for r in rows])
        cases.append((entry["name"], bool(entry.get("new_contacts")), actions, positions))
    return cases


def main():
    ap = argparse.ArgumentParser(description="Fit FetchPhysics' gripper model to MuJoCo's free-space traces.")
    ap.add_argument("--free-only", action="store_true", help="fit the `free` traces only, not the task paths")
    ap.add_argument("--no-reach", action="store_true", help="without the reach limit")
    ap.add_argument("--hold-out", default="", help="comma-separated trace names left out of the fit")
    args = ap.parse_args()
    held = set(filter(None, args.hold_out.split(",")))
    cases = load()
    fitted = [c for c in cases if not c[1] and c[0] not in held and not (args.free_only and "path" in c[0])]
    actions, positions = np.stack([c[2] for c in fitted]), np.stack([c[3] for c in fitted])
    reach = not args.no_reach

    def residuals(p):
        return (simulate(p, actions, positions[:, 0], reach) - positions).ravel()

    p0 = np.array([3000.0, 100.0] + [0.0] * 15 + [0.5, 0, 0, 0, 0.5, 0, 0, 0, 0.5]
                  + [-1.2] * 3 + [0.0] * 3 + [0.6735, -0.03, 0.32])
    scale = np.array([1000.0, 30.0] + [0.1] * 15 + [0.3] * 9 + [1.0] * 3 + [3.0] * 3 + [0.02] * 3)
    p = least_squares(residuals, p0, x_scale=scale, max_nfev=200).x
    q = unpack(p)
    fmt = lambda a: np.array2string(np.asarray(a), precision=6, separator=", ", floatmode="maxprec")
    print(f"weld_stiffness: {q['k']:.1f}\nweld_damping: {q['c']:.2f}")
    print("drift_weights:", fmt(q["W"]))
    print("recoil_gain:", fmt(q["G"]))
    print("recoil_log_time:", fmt(q["log_tau"]), "recoil_log_time_per_dx:", fmt(q["log_tau_dx"]))
    print(f"reach: {q['L']:.5f}, reach_radial_offset: {q['radial']:.5f}, reach_up_offset: {q['up']:.5f}")
    all_actions, all_positions = np.stack([c[2] for c in cases]), np.stack([c[3] for c in cases])
    errors = np.linalg.norm(simulate(p, all_actions, all_positions[:, 0], reach) - all_positions, axis=2)[:, 1:] * 1000
    groups = [(prefix, np.array([c[0].startswith(prefix) for c in cases]))
              for prefix in ("free_reach", "free_pp", "free_path_push", "free_path_pick")]
    if held:
        groups.append(("held out", np.array([c[0] in held for c in cases])))
    for name, rows in groups:
        print(f"{name}: error mean {errors[rows].mean():.1f} mm, max {errors[rows].max():.1f} mm")


if __name__ == "__main__":
    main()
