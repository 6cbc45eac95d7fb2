"""The training half of `make demo`: SAC+HER on FetchReach-v4 with the
paper's sparse reward and its best shaped reward, side by side.

Both runs train at once (one core each) for a small budget, then their
evaluation success rates are printed against timesteps.

    .venv/bin/python examples/demo_train.py [--timesteps 5000] [--out runs/demo]
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import os
import subprocess
import sys
import time
from pathlib import Path

REWARDS = ["rewards/paper/vanilla.reward", "rewards/paper/axes_priority.reward"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timesteps", type=int, default=5000)
    ap.add_argument("--eval-freq", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/demo")
    args = ap.parse_args()

    rewardc = Path(sys.executable).with_name("rewardc")
    runs = {Path(r).stem: Path(args.out) / Path(r).stem for r in REWARDS}
    Path(args.out).mkdir(parents=True, exist_ok=True)
    start = time.time()
    procs = []
    # Each log stays open while its run writes it.
    with contextlib.ExitStack() as logs:
        for reward, (name, out) in zip(REWARDS, runs.items(), strict=True):
            cmd = [
                str(rewardc),
                "train",
                reward,
                "--env",
                "FetchReach-v4",
                "--algo",
                "sac",
                "--timesteps",
                str(args.timesteps),
                "--seed",
                str(args.seed),
                "--eval-freq",
                str(args.eval_freq),
                "--out",
                str(out),
            ]
            if (out / "evaluations.csv").exists():
                cmd.append("--resume")
            print("$", " ".join(cmd), flush=True)
            log = logs.enter_context(open(Path(args.out) / f"{name}.log", "w"))
            procs.append(
                subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env={**os.environ, "TQDM_DISABLE": "1"})
            )
        failed = [p.wait() for p in procs]
    if any(failed):
        print(f"a training run failed; see the logs in {args.out}/", file=sys.stderr)
        return 1

    table: dict[int, dict[str, str]] = {}
    for name, out in runs.items():
        with open(out / "evaluations.csv") as f:
            for row in csv.DictReader(f):
                table.setdefault(int(row["timesteps"]), {})[name] = row["success_rate"]
    names = list(runs)
    print(f"\nSAC+HER on FetchReach-v4, seed {args.seed}: evaluation success rate ({time.time() - start:.0f} s wall)")
    print(f"{'timesteps':>10}  " + "  ".join(f"{n:>14}" for n in names))
    for t in sorted(table):
        print(f"{t:>10}  " + "  ".join(f"{float(table[t].get(n, 'nan')):>14.2f}" for n in names))
    return 0


if __name__ == "__main__":
    sys.exit(main())
