"""Brax PPO on Playground's CartpoleBalance (MJX, CPU JAX): the env's own reward, the `.reward`
that equals it (rewards/playground/CartpoleBalance.reward, through rewardc.playground), and a
variant `.reward` (variant.reward: the mean of the four factors instead of their product).

Every run also reports the env's own reward of its episodes (``eval/episode_env_reward``), so
the variant is judged on the same scale. Writes results.json (every evaluation of every run)
and curves.png here.

    .venv/bin/python studies/playground-cartpole-balance/run.py [--seeds 3] [--timesteps N]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pathlib
import platform
import sys
import time
from typing import Any

os.environ.setdefault("JAX_PLATFORMS", "cpu")

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "python"))

ENV = "CartpoleBalance"
REWARDS = {"env": None, "reward": ROOT / "rewards" / "playground" / f"{ENV}.reward", "variant": HERE / "variant.reward"}


def run(which: str, seed: int, args: argparse.Namespace) -> list[dict[str, float]]:
    # The simulator stack is imported here, so --merge and --plot-only start in a second.
    import jax
    import jax.numpy as jnp
    from brax.training.agents.ppo import train as ppo
    from mujoco_playground import registry, wrapper

    from playground_tests import brax_compat

    brax_compat.install()

    class EnvReward(wrapper.Wrapper):  # type: ignore[misc]
        """Keeps the env's own reward in ``metrics["env_reward"]``, whatever reward replaces it."""

        def reset(self, rng: jax.Array) -> Any:
            s = self.env.reset(rng)
            return s.replace(metrics={**s.metrics, "env_reward": jnp.zeros_like(s.reward)})

        def step(self, state: Any, action: jax.Array) -> Any:
            s = self.env.step(state, action)
            return s.replace(metrics={**s.metrics, "env_reward": s.reward})

    env = EnvReward(registry.load(ENV, config_overrides={"impl": "jax"}))
    path = REWARDS[which]
    if path is not None:
        import rewardc
        from rewardc import playground

        env = playground.with_reward(env, rewardc.load(path))  # the JAX backend (rewardc.jax.compile)
    evals: list[dict[str, float]] = []
    t0 = time.time()

    def progress(step: int, metrics: dict[str, Any]) -> None:
        row = {"step": int(step), "wall_s": time.time() - t0}
        row.update({k: float(v) for k, v in metrics.items() if k.startswith("eval/episode_")})
        evals.append(row)
        print(which, seed, row["step"], round(row.get("eval/episode_env_reward", 0.0), 2), flush=True)

    ppo.train(
        environment=env,
        num_timesteps=args.timesteps,
        num_evals=args.evals,
        episode_length=args.episode_length,
        num_envs=args.envs,
        num_eval_envs=args.eval_envs,
        batch_size=args.envs,
        num_minibatches=4,
        unroll_length=20,
        num_updates_per_batch=4,
        discounting=0.97,
        learning_rate=1e-3,
        entropy_cost=1e-2,
        reward_scaling=10.0,
        normalize_observations=True,
        wrap_env_fn=wrapper.wrap_for_brax_training,
        progress_fn=progress,
        seed=seed,
    )
    return evals


def plot(results: dict[str, Any], out: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6, 4))
    for which, runs in results["runs"].items():
        steps = np.array([r["step"] for r in runs[0]])
        ys = np.array([[r["eval/episode_env_reward"] for r in evals] for evals in runs])
        label = {"env": "env's own reward", "reward": ".reward (equal)", "variant": "variant .reward"}[which]
        style = {"env": "-", "reward": "--", "variant": "-"}[which]  # dashed: visible where it equals the env's
        ax.plot(steps, ys.mean(0), style, label=f"{label} (n={len(runs)})")
        ax.fill_between(steps, ys.min(0), ys.max(0), alpha=0.2)
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"episode return, env's own reward ({results['episode_length']} steps)")
    ax.set_title(f"Brax PPO, Playground {ENV} (MJX, CPU)\nmean over seeds; band: min to max", fontsize=10)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def summarize(results: dict[str, Any]) -> dict[str, Any]:
    """Per seed, the last evaluation's return under the env's own reward; the paired differences
    of the `.reward` (and the variant) from the env's reward, seed by seed; whether the env's and
    the `.reward`'s evaluation curves are bit for bit the same."""
    key = "eval/episode_env_reward"
    final = {which: [evals[-1][key] for evals in runs] for which, runs in results["runs"].items()}
    out: dict[str, Any] = {"final_return": final, "paired_difference_from_env": {}}
    for which in final:
        if which != "env" and "env" in final:
            n = min(len(final["env"]), len(final[which]))
            out["paired_difference_from_env"][which] = [final[which][i] - final["env"][i] for i in range(n)]
    env_runs, reward_runs = results["runs"].get("env", []), results["runs"].get("reward", [])
    pairs = list(zip(env_runs, reward_runs, strict=False))
    out["env_vs_reward_identical_evaluations"] = [
        all(a.get(k) == b.get(k) for a, b in zip(ea, eb, strict=True) for k in (key, "step")) for ea, eb in pairs
    ]
    out["env_vs_reward_max_abs_difference"] = [
        max(abs(a[key] - b[key]) for a, b in zip(ea, eb, strict=True)) for ea, eb in pairs
    ]
    return out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--timesteps", type=int, default=200_000)
    p.add_argument("--evals", type=int, default=6)
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--eval-envs", type=int, default=32, help="episodes per evaluation")
    p.add_argument("--episode-length", type=int, default=200)
    p.add_argument("--only", choices=list(REWARDS), action="append")
    p.add_argument("--plot-only", action="store_true")
    p.add_argument(
        "--merge",
        nargs="+",
        metavar="STEM",
        help="join the runs of STEM.json files (one reward each, run in parallel) into --out's files and the plot",
    )
    p.add_argument("--out", default="results", help="results file stem, written here (STEM.json, STEM.csv)")
    p.add_argument(
        "--cache",
        default=str(pathlib.Path.home() / ".cache" / "rewardc-study-xla"),
        help="JAX's persistent compilation cache: later seeds of a reward reuse the first seed's programs",
    )
    args = p.parse_args()
    out = HERE / f"{args.out}.json"
    if args.plot_only:
        plot(json.loads(out.read_text()), HERE / "curves.png")
        return
    if args.merge:
        parts = [json.loads((HERE / f"{stem}.json").read_text()) for stem in args.merge]
        merged = {**parts[0], "command": [part["command"] for part in parts], "runs": {}, "timing": {}}
        for part in parts:
            for which, runs in part["runs"].items():
                merged["runs"].setdefault(which, []).extend(runs)
                merged["timing"].setdefault(which, []).extend(part["timing"][which][: len(runs)])
        merged["summary"] = summarize(merged)
        out.write_text(json.dumps(merged, indent=1) + "\n")
        write_csv(merged, out.with_suffix(".csv"))
        plot(merged, HERE / "curves.png")
        print(json.dumps(merged["summary"], indent=1))
        return
    import jax
    import mujoco

    if args.cache:
        jax.config.update("jax_compilation_cache_dir", args.cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)

    results: dict[str, Any] = {
        "env": ENV,
        "timesteps": args.timesteps,
        "episode_length": args.episode_length,
        "num_envs": args.envs,
        "num_eval_envs": args.eval_envs,
        "versions": {"python": platform.python_version(), "jax": jax.__version__, "mujoco": mujoco.__version__},
        "command": " ".join(sys.argv),
        "runs": {},
    }
    results["timing"] = {}
    for which in args.only or list(REWARDS):
        results["runs"][which], results["timing"][which] = [], []
        for seed in range(args.seeds):
            wall, cpu = time.time(), time.process_time()
            results["runs"][which].append(run(which, seed, args))
            results["timing"][which].append(
                {"seed": seed, "wall_s": time.time() - wall, "cpu_s": time.process_time() - cpu}
            )
            out.write_text(json.dumps(results, indent=1) + "\n")
            write_csv(results, out.with_suffix(".csv"))
    plot(results, HERE / "curves.png")


def write_csv(results: dict[str, Any], out: pathlib.Path) -> None:
    """One row per evaluation: reward, seed, then brax's eval metrics and the wall time."""
    rows = [
        {"reward": which, "seed": seed, **row}
        for which, runs in results["runs"].items()
        for seed, evals in enumerate(runs)
        for row in evals
    ]
    keys = list(dict.fromkeys(k for row in rows for k in row))
    with out.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
