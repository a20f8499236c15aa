"""TD3's published HalfCheetah curves as a CSV for `agent plot --reference`.

Fujimoto et al. 2018 ("Addressing Function Approximation Error in Actor-Critic Methods") publish their
learning curves in github.com/sfujim/TD3 (MIT licence), `learning_curves/HalfCheetah/TD3_HalfCheetah-v1_S.npy`
for seeds S = 0..9: 201 evaluations each, every 5,000 steps over 1 M steps, the first of the untrained
policy, each the mean return of 10 episodes without exploration noise (the repository's README). This
writes the first `--max-steps` of them as `env_steps,seed_0,...,seed_9`.

    git clone https://github.com/sfujim/TD3 /tmp/TD3     # commit 34770cc was read
    python tools/reference_curves/td3_halfcheetah.py --curves /tmp/TD3/learning_curves/HalfCheetah \
        --out docs/data/sfujim-TD3-HalfCheetah-v1.csv
"""

import argparse
import os
import sys

import numpy as np

EVAL_EVERY = 5000


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--curves", required=True, help="sfujim/TD3's learning_curves/HalfCheetah folder")
    parser.add_argument("--out", required=True, help="CSV to write")
    parser.add_argument("--max-steps", type=int, default=200_000, help="last environment step kept (200,000)")
    args = parser.parse_args()

    seeds = []
    for seed in range(10):
        path = os.path.join(args.curves, f"TD3_HalfCheetah-v1_{seed}.npy")
        if not os.path.isfile(path):
            print(f"error: {path}: missing", file=sys.stderr)
            return 1
        curve = np.load(path)
        if curve.ndim != 1 or len(curve) != 201:
            print(f"error: {path}: expected 201 evaluations, found shape {curve.shape}", file=sys.stderr)
            return 1
        seeds.append(curve)
    rows = args.max_steps // EVAL_EVERY + 1
    lines = ["env_steps," + ",".join(f"seed_{s}" for s in range(len(seeds)))]
    for i in range(rows):
        lines.append(f"{i * EVAL_EVERY}," + ",".join(f"{curve[i]:.3f}" for curve in seeds))
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, args.out)
    mean = np.mean([c[:rows] for c in seeds], axis=0)
    print(f"wrote {rows} rows of {len(seeds)} seeds to {args.out}; mean at {args.max_steps} steps: {mean[-1]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
