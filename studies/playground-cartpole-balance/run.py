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
import json
import os
import pathlib
import platform
import sys
import time
from typing import Any

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax
import jax.numpy as jnp
from brax.training.agents.ppo import train as ppo
from mujoco_playground import registry, wrapper

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "python"))

from playground_tests import brax_compat  # noqa: E402

brax_compat.install()
ENV = "CartpoleBalance"
REWARDS = {"env": None, "reward": ROOT / "rewards" / "playground" / f"{ENV}.reward", "variant": HERE / "variant.reward"}


class EnvReward(wrapper.Wrapper):  # type: ignore[misc]
    """Keeps the env's own reward in ``metrics["env_reward"]``, whatever reward replaces it."""

    def reset(self, rng: jax.Array) -> Any:
        s = self.env.reset(rng)
        return s.replace(metrics={**s.metrics, "env_reward": jnp.zeros_like(s.reward)})

    def step(self, state: Any, action: jax.Array) -> Any:
        s = self.env.step(state, action)
        return s.replace(metrics={**s.metrics, "env_reward": s.reward})


def run(which: str, seed: int, args: argparse.Namespace) -> list[dict[str, float]]:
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
        num_eval_envs=args.envs,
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
        ax.plot(steps, ys.mean(0), label=f"{label} (n={len(runs)})")
        ax.fill_between(steps, ys.min(0), ys.max(0), alpha=0.2)
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"episode return, env's own reward ({results['episode_length']} steps)")
    ax.set_title(f"Brax PPO on Playground {ENV} (MJX, CPU); band: min-max over seeds")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--timesteps", type=int, default=200_000)
    p.add_argument("--evals", type=int, default=6)
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--episode-length", type=int, default=200)
    p.add_argument("--only", choices=list(REWARDS), action="append")
    p.add_argument("--plot-only", action="store_true")
    args = p.parse_args()
    out = HERE / "results.json"
    if args.plot_only:
        plot(json.loads(out.read_text()), HERE / "curves.png")
        return
    import mujoco

    results: dict[str, Any] = {
        "env": ENV,
        "timesteps": args.timesteps,
        "episode_length": args.episode_length,
        "num_envs": args.envs,
        "versions": {"python": platform.python_version(), "jax": jax.__version__, "mujoco": mujoco.__version__},
        "command": " ".join(sys.argv),
        "runs": {},
    }
    for which in args.only or list(REWARDS):
        results["runs"][which] = [run(which, seed, args) for seed in range(args.seeds)]
        out.write_text(json.dumps(results, indent=1) + "\n")
    plot(results, HERE / "curves.png")


if __name__ == "__main__":
    main()
