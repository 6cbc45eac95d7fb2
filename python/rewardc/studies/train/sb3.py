"""Stable-Baselines3 for `rewardc train`: environments, logs, callbacks, algorithms and normalization.

Everything here imports SB3 (and torch) inside the function that needs it, so that importing
`rewardc.studies.train` (for `--help`, or `train`'s signature) stays fast.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import checkpoint as _ckpt
from .. import hyperparams as hyper
from .. import runfiles

if TYPE_CHECKING:
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from ...protocols import RewardLike
    from .run import RunDirectory

__all__ = [
    "TERM_PREFIX",
    "algo_class",
    "callbacks",
    "ensure_registered",
    "is_goal_env",
    "logger",
    "make_env",
    "model_kwargs",
    "normalization",
    "normalization_record",
    "wrapper_chain",
]

#: The SB3 log keys of the reward's terms (`rewardc/term/NAME`).
TERM_PREFIX = "rewardc/term/"


# -- environments ---------------------------------------------------------------------------------


def ensure_registered(env_id: str) -> None:
    import gymnasium as gym

    if env_id in gym.registry:
        return
    import contextlib
    import io

    # On import, gymnasium-robotics 1.4.2 prints a notice about its Adroit envs to stderr; keep the
    # rest of what it might print.
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            import gymnasium_robotics
        gym.register_envs(gymnasium_robotics)
    except ImportError:  # pragma: no cover - gymnasium-robotics is a requirement
        pass
    finally:
        rest = [line for line in captured.getvalue().splitlines() if "AdroitHand" not in line]
        if rest:
            print("\n".join(rest), file=sys.stderr)


def make_env(env_id: str, reward: RewardLike, her: bool) -> Monitor:
    """One training or evaluation environment: the task, with the compiled reward, under a Monitor."""
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    from ...wrappers import wrap

    ensure_registered(env_id)
    return Monitor(wrap(gym.make(env_id), reward, her=her))


def is_goal_env(env: Any) -> bool:
    from gymnasium import spaces

    space = env.observation_space
    return isinstance(space, spaces.Dict) and {"observation", "achieved_goal", "desired_goal"} <= set(space.spaces)


# -- logging --------------------------------------------------------------------------------------


def _csv_output_format() -> type[Any]:
    from stable_baselines3.common.logger import CSVOutputFormat, filter_excluded_keys

    class AppendingCSVOutputFormat(CSVOutputFormat):
        """SB3's CSV log, continuing an existing file (for `--resume`) instead of truncating it.

        Rows are appended; when a row brings new columns, the whole file is rewritten
        with the wider header atomically (SB3 rewrites it in place, which a kill could
        leave half-written).
        """

        def __init__(self, filename: str):
            self.path = Path(filename)
            self.file = self.path.open("a+")
            self.file.seek(0)
            header = self.file.readline().rstrip("\n")
            self.file.seek(0, os.SEEK_END)
            self.separator = ","
            self.quotechar = '"'
            self.keys: list[str] = header.split(self.separator) if header else []

        def write(self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]], step: int = 0) -> None:
            extra = [k for k in filter_excluded_keys(key_values, key_excluded, "csv") if k not in self.keys]
            if extra:
                self.file.flush()
                rows = self.path.read_text().splitlines()[1:]
                self.keys.extend(extra)
                pad = self.separator * len(extra)
                runfiles.write_text(
                    self.path,
                    "".join(f"{line}\n" for line in [self.separator.join(self.keys)] + [r + pad for r in rows]),
                )
                self.file.close()
                self.file = self.path.open("a+")
            super().write(key_values, key_excluded, step)  # no new keys left: SB3 appends the row

    return AppendingCSVOutputFormat


def logger(out: Path, stdout: bool) -> Logger:
    from stable_baselines3.common.logger import HumanOutputFormat, Logger, TensorBoardOutputFormat

    formats = [_csv_output_format()(str(out / "progress.csv")), TensorBoardOutputFormat(str(out / "tb"))]
    if stdout:
        formats.append(HumanOutputFormat(sys.stdout))
    return Logger(folder=str(out), output_formats=formats)


# -- callbacks ------------------------------------------------------------------------------------


def callbacks() -> tuple[
    type[BaseCallback], Callable[..., Any], Callable[[RunDirectory, int, _ckpt.StopRequest | None], BaseCallback]
]:
    """The callback classes (built lazily: importing SB3 takes a second).

    The evaluation callback's type is left open: `train` also calls its `evaluate`.
    """
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    class TermsCallback(BaseCallback):
        """Logs the mean of every reward term over the steps since the last dump, as `rewardc/term/NAME`."""

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                for name, value in info.get("reward_terms", {}).items():
                    self.logger.record_mean(TERM_PREFIX + name, value)
            return True

    class EvaluationCallback(BaseCallback):
        """Evaluates the deterministic policy every `freq` timesteps (counted by `num_timesteps`, so resumes keep the schedule)."""

        def __init__(self, run: RunDirectory, eval_env: Any, freq: int, episodes: int):
            super().__init__()
            self.run, self.eval_env, self.freq, self.episodes = run, eval_env, freq, episodes
            self.last_eval = -1

        def _on_training_start(self) -> None:
            done = [int(r["timesteps"]) for r in self.run.evaluations]
            self.last_eval = max(done, default=-1)
            if self.freq > 0 and self.num_timesteps == 0 and self.last_eval < 0:
                self.evaluate()

        def _on_step(self) -> bool:
            if self.freq > 0 and self.num_timesteps // self.freq > max(self.last_eval, 0) // self.freq:
                self.evaluate()
            return True

        def evaluate(self) -> dict[str, float]:
            sync_envs_normalization(self.training_env, self.eval_env)
            successes: list[float] = []
            term_sums: dict[str, float] = {}
            steps = 0

            def on_step(locals_: dict[str, Any], _globals: dict[str, Any]) -> None:
                nonlocal steps
                info = locals_["info"]
                steps += 1
                for name, value in info.get("reward_terms", {}).items():
                    term_sums[name] = term_sums.get(name, 0.0) + value
                if locals_["done"] and "is_success" in info:
                    successes.append(float(info["is_success"]))

            rewards, lengths = evaluate_policy(
                self.model,
                self.eval_env,
                n_eval_episodes=self.episodes,
                deterministic=True,
                return_episode_rewards=True,
                callback=on_step,
                warn=False,
            )
            row = {
                "timesteps": int(self.num_timesteps),
                "success_rate": float(np.mean(successes)) if successes else float("nan"),
                "mean_reward": float(np.mean(rewards)),
                "std_reward": float(np.std(rewards)),
                "mean_ep_length": float(np.mean(lengths)),
                "wall_time": self.run.wall_time(),
            }
            self.run.add_evaluation(row)
            for key in ("mean_reward", "std_reward", "mean_ep_length", "success_rate"):
                self.logger.record(f"eval/{key}", row[key])
            for name, total in term_sums.items():
                self.logger.record(f"eval/term/{name}", total / max(steps, 1))
            self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
            self.logger.dump(self.num_timesteps)
            self.last_eval = self.num_timesteps
            return row

    class CheckpointCallback(BaseCallback):
        """Checkpoints every `freq` timesteps, and stops training after a checkpoint when `stop` was signalled.

        Both happen at a rollout's start: the previous step's transition is in the
        replay buffer and its gradient steps are done, so the checkpoint is consistent.
        """

        def __init__(self, run: RunDirectory, freq: int, stop: _ckpt.StopRequest | None = None):
            super().__init__()
            self.run, self.freq, self.stop = run, freq, stop
            self.last = 0

        def _on_training_start(self) -> None:
            self.last = self.num_timesteps

        def _on_rollout_start(self) -> None:
            if self.stop is not None and self.stop.signum is not None:
                self.run.checkpoint(self.model)
                raise _ckpt.StopTraining
            if self.freq > 0 and self.num_timesteps // self.freq > self.last // self.freq:
                self.run.checkpoint(self.model)
                self.last = self.num_timesteps

        def _on_step(self) -> bool:
            return True

    return TermsCallback, EvaluationCallback, CheckpointCallback


# -- algorithms -----------------------------------------------------------------------------------


def algo_class(algo: str) -> type[OffPolicyAlgorithm]:
    if algo == "tqc":
        from sb3_contrib import TQC

        return TQC
    if algo == "ddpg":
        from ..algos import EpsilonRandomDDPG

        return EpsilonRandomDDPG
    import stable_baselines3 as sb3

    classes: dict[str, type[OffPolicyAlgorithm]] = {"sac": sb3.SAC, "td3": sb3.TD3}
    return classes[algo]


def _schedule(value: Any) -> Any:
    """The zoo's `lin_X` learning-rate schedules (X at the start, 0 at the end)."""
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value[4:])
        return lambda progress_remaining: progress_remaining * start
    return value


def model_kwargs(
    hp: Mapping[str, Any], algo: str, action_dim: int, her: bool, buffer_cap: int
) -> tuple[str, dict[str, Any]]:
    """The algorithm's constructor arguments from the hyperparameters (minus the keys `train` reads itself)."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    kwargs = {k: v for k, v in hp.items() if k not in hyper.SPECIAL_KEYS}
    kwargs["learning_rate"] = _schedule(kwargs.get("learning_rate", 3e-4))
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    if "buffer_size" in kwargs:
        kwargs["buffer_size"] = int(min(int(kwargs["buffer_size"]), buffer_cap))
    noise = hp.get("noise_type")
    if noise:
        std = float(hp.get("noise_std", 0.1)) * np.ones(action_dim)
        if noise == "normal":
            kwargs["action_noise"] = NormalActionNoise(np.zeros(action_dim), std)
        elif noise == "ornstein-uhlenbeck":
            kwargs["action_noise"] = OrnsteinUhlenbeckActionNoise(np.zeros(action_dim), std)
        else:
            raise ValueError(f"unknown noise_type `{noise}`; use `normal` or `ornstein-uhlenbeck`")
    if her:
        from ...her import RewardHerReplayBuffer

        kwargs["replay_buffer_class"] = RewardHerReplayBuffer
        kwargs["replay_buffer_kwargs"] = dict(kwargs.get("replay_buffer_kwargs") or {})
    else:
        kwargs.pop("replay_buffer_kwargs", None)
    return str(hp.get("policy", "MultiInputPolicy")), kwargs


# -- normalization and wrappers --------------------------------------------------------------------


def normalization(hp: Mapping[str, Any], norm_reward: bool) -> tuple[bool, dict[str, Any]]:
    """Whether to wrap in `VecNormalize`, and its arguments.

    The hyperparameters' `normalize` (the zoo's key: `true`, or a mapping of `VecNormalize`
    arguments) decides observation normalization; the reward is normalized only with
    `norm_reward` (or an explicit `normalize: {norm_reward: true}`), with a warning.
    """
    normalize = hp.get("normalize", False)
    kwargs: dict[str, Any] = dict(normalize) if isinstance(normalize, Mapping) else {}
    kwargs.setdefault("norm_obs", bool(normalize))
    explicit = bool(kwargs.get("norm_reward", False))
    kwargs["norm_reward"] = bool(norm_reward) or explicit
    if not kwargs["norm_obs"] and not kwargs["norm_reward"]:
        return False, {}
    if "gamma" in hp:
        kwargs.setdefault("gamma", hp["gamma"])  # as the zoo does
    if kwargs["norm_reward"]:
        warnings.warn(
            "reward normalization is on: every training reward is divided by the running std of the "
            "discounted return, which rescales the reward being studied",
            stacklevel=3,
        )
    return True, kwargs


def wrapper_chain(venv: Any) -> list[str]:
    """The wrappers around the task, outermost first (vector wrappers, then the first env's gym wrappers)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

    chain: list[str] = []
    while isinstance(venv, VecEnvWrapper):
        if isinstance(venv, VecNormalize):
            chain.append(f"VecNormalize({_fmt_kwargs(normalization_record(venv))})")
        else:
            chain.append(type(venv).__name__)
        venv = venv.venv
    chain.append(f"{type(venv).__name__}(n_envs={venv.num_envs})")
    env = venv.envs[0] if hasattr(venv, "envs") else None
    while env is not None:
        chain.append(type(env).__name__)
        env = getattr(env, "env", None)
    return chain


def _fmt_kwargs(values: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in values.items() if k not in ("observations", "reward"))


def normalization_record(vec_normalize: Any) -> dict[str, Any]:
    """What the training environment normalizes (`observations`, `reward`), and with which settings."""
    if vec_normalize is None:
        return {"observations": False, "reward": False}
    return {
        "observations": bool(vec_normalize.norm_obs),
        "reward": bool(vec_normalize.norm_reward),
        "norm_obs": bool(vec_normalize.norm_obs),
        "norm_reward": bool(vec_normalize.norm_reward),
        "clip_obs": float(vec_normalize.clip_obs),
        "clip_reward": float(vec_normalize.clip_reward),
        "gamma": float(vec_normalize.gamma),
        "epsilon": float(vec_normalize.epsilon),
    }
