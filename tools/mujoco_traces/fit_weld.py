"""Fit the gripper model of `sim/src/fetch/physics.rs` (`FetchPhysics`) to MuJoCo's free-space traces.

The Rust simulator replaces MuJoCo's mocap weld and 7-joint arm with one rotation-locked gripper body.
Per 40 ms action, `target = x_at_step_start + 0.05 * action[:3]`, and in each of 4 substeps of h = 10 ms:

    v <- (v + h k (target - x) + h c v_drift) / (1 + h c + h^2 k)      implicit weld spring-damper
    v_drift = W @ [dx, dy, dz, dx^2, dz^2] + recoil - pull max(dist - L, 0) n     d = x - reset position
    v <- v - max(v.n - (L_hard - dist) / h, 0) n                                   the arm's hard reach
    x <- x + h v
    recoil <- lam recoil - (1 - lam) tau (G @ v),  lam = exp(-h / tau),  tau = exp(log_tau + log_tau_dx * dx)

* `W` is the arm's gravity drift at a pose (mocap reset onto the gripper every step).
* `recoil` is the arm's memory of its own motion: MuJoCo's arm lags a fast move and then creeps back for
  up to a second (slower when stretched), which a drift that depends on the pose alone cannot show.
* The reach: toward the elbow's full stretch MuJoCo's gripper slows, tilts in the soft weld, and springs
  back when the command stops; at full stretch it stops. `dist` is the distance from the circle that the
  shoulder-lift joint draws around the shoulder-pan axis (centre and radius from the URDF) to the point
  `x + (radial_offset outward, up_offset up)`, `n` its outward direction. Beyond `L` the arm pulls the
  gripper back at `pull` (1/s) times the excess; `L_hard` is where it stops.

This script reproduces the Rust integration exactly and least-squares fits every parameter to the
`free`, `free-path` and `free-edge` traces in tests/data/mujoco, leaving out traces in which MuJoCo's arm touched
something (`new_contacts`: the upper arm against the head in one pick path and two edge traces; the
gripper model has no arm to collide). Run: .venv/bin/pip install -r tools/mujoco_traces/requirements.txt scipy &&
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
# reset torso height (checked against sim::display_arm by a Rust test).
SHOULDER_PAN_XY = np.array([0.7245, 0.7441])
SHOULDER_LIFT_RADIUS = 0.117
SHOULDER_LIFT_Z = 0.78726
# The `free-edge` traces push past the goal range (up to 0.99 m high, 0.36 m sideways) to find where the
# reach stops the gripper; they count half, so that the fit favours the motions the tasks make.
EDGE_WEIGHT = 0.5


def unpack(p):
    return dict(k=p[0], c=p[1], W=p[2:17].reshape(3, 5), G=p[17:26].reshape(3, 3),
                log_tau=p[26:29], log_tau_dx=p[29:32], L=p[32], radial=p[33], up=p[34], kappa=p[35], L_hard=p[36])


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
            radial = x[:, :2] - SHOULDER_PAN_XY
            rho = np.linalg.norm(radial, axis=1)
            out_r = rho + q["radial"] - SHOULDER_LIFT_RADIUS
            out_z = x[:, 2] + q["up"] - SHOULDER_LIFT_Z
            dist = np.sqrt(out_r ** 2 + out_z ** 2)
            n = np.concatenate([radial / rho[:, None] * (out_r / dist)[:, None], (out_z / dist)[:, None]], axis=1)
            pull_back = q["kappa"] * np.maximum(dist - q["L"], 0.0) if reach else 0.0 * dist
            v_drift = features @ q["W"].T + recoil - pull_back[:, None] * n
            v = (v + H * q["k"] * (target - x) + H * q["c"] * v_drift) / (1 + H * q["c"] + H * H * q["k"])
            if reach:
                hard_excess = np.maximum((v * n).sum(axis=1) - (q["L_hard"] - dist) / H, 0.0)
                v = v - hard_excess[:, None] * n
            x = x + H * v
            tau = np.exp(q["log_tau"][None, :] + q["log_tau_dx"][None, :] * d[:, 0:1])
            lam = np.exp(-H / tau)
            recoil = lam * recoil - (1 - lam) * tau * (v @ q["G"].T)
        out.append(x.copy())
    return np.stack(out, axis=1)


def load():
    cases = []
    for entry in json.loads((DATA / "manifest.json").read_text()):
        if entry["kind"] not in ("free", "free-path", "free-edge"):
            continue
        actions = np.loadtxt(DATA / f"{entry['name']}.actions.csv", delimiter=",", skiprows=1)
        rows = list(csv.DictReader(open(DATA / f"{entry['name']}.trace.csv")))
        positions = np.array([[float(r[f"obs_{i}"]) for i in range(3)] for r in rows])
        cases.append((entry["name"], entry["kind"], bool(entry.get("new_contacts")), actions, positions))
    return cases


def main():
    ap = argparse.ArgumentParser(description="Fit FetchPhysics' gripper model to MuJoCo's free-space traces.")
    ap.add_argument("--free-only", action="store_true", help="fit the `free` traces only, not the task paths and edges")
    ap.add_argument("--no-reach", action="store_true", help="without the reach limit")
    ap.add_argument("--hold-out", default="", help="comma-separated trace names left out of the fit")
    args = ap.parse_args()
    held = set(filter(None, args.hold_out.split(",")))
    cases = load()
    fitted = [c for c in cases if not c[2] and c[0] not in held and not (args.free_only and c[1] != "free")]
    actions, positions = np.stack([c[3] for c in fitted]), np.stack([c[4] for c in fitted])
    reach = not args.no_reach

    weights = np.array([EDGE_WEIGHT if c[1] == "free-edge" else 1.0 for c in fitted])[:, None, None]

    def residuals(p):
        return ((simulate(p, actions, positions[:, 0], reach) - positions) * weights).ravel()

    p0 = np.array([3000.0, 100.0] + [0.0] * 15 + [0.5, 0, 0, 0, 0.5, 0, 0, 0, 0.5]
                  + [-1.2] * 3 + [0.0] * 3 + [0.6735, 0.0, 0.325, 1.0, 0.9])
    scale = np.array([1000.0, 30.0] + [0.1] * 15 + [0.3] * 9 + [1.0] * 3 + [3.0] * 3 + [0.02] * 3 + [1.0, 0.02])
    p = least_squares(residuals, p0, x_scale=scale, max_nfev=200).x
    q = unpack(p)
    fmt = lambda a: np.array2string(np.asarray(a), precision=6, separator=", ", floatmode="maxprec")
    print(f"weld_stiffness: {q['k']:.1f}\nweld_damping: {q['c']:.2f}")
    print("drift_weights:", fmt(q["W"]))
    print("recoil_gain:", fmt(q["G"]))
    print("recoil_log_time:", fmt(q["log_tau"]), "recoil_log_time_per_dx:", fmt(q["log_tau_dx"]))
    print(f"reach: {q['L']:.5f}, reach_radial_offset: {q['radial']:.5f}, reach_up_offset: {q['up']:.5f}, reach_pull: {q['kappa']:.4f}, reach_hard: {q['L_hard']:.5f}")
    all_actions, all_positions = np.stack([c[3] for c in cases]), np.stack([c[4] for c in cases])
    errors = np.linalg.norm(simulate(p, all_actions, all_positions[:, 0], reach) - all_positions, axis=2)[:, 1:] * 1000
    groups = [(prefix, np.array([c[0].startswith(prefix) for c in cases]))
              for prefix in ("free_reach", "free_pp", "free_path_push", "free_path_pick", "free_edge")]
    if held:
        groups.append(("held out", np.array([c[0] in held for c in cases])))
    for name, rows in groups:
        print(f"{name}: error mean {errors[rows].mean():.1f} mm, max {errors[rows].max():.1f} mm")


if __name__ == "__main__":
    main()
