"""`rewardc train`: Stable-Baselines3 (+ HER) on a Gymnasium-Robotics task with a compiled reward.

    rewardc train rewards/paper/axes_priority.reward --env FetchReach-v4 --algo sac \\
        --timesteps 5000 --seed 0 --out runs/axes

What a run directory holds:

| file | what |
| --- | --- |
| `run.json` | reward (name, path, params, IR), env, algo, seed, timesteps, hyperparameters and their sources, the effective wrappers and normalization, provenance (git commit and dirty flag, versions, full command, CPU), result |
| `evaluations.csv` | one row per evaluation: `timesteps, success_rate, mean_reward, std_reward, mean_ep_length, wall_time` |
| `progress.csv`, `tb/` | SB3's logs (CSV, TensorBoard): `rollout/*`, `train/*`, `eval/*` (with `eval/success_rate`) and `rewardc/term/NAME` (the mean of each term per step) |
| `checkpoints/step_N/` | `model.zip`, `replay_buffer.pkl` (and `vecnormalize.pkl`) and `checkpoint.json` (their sizes and SHA-256), every `--checkpoint-freq` steps, on SIGINT/SIGTERM and at the end; `checkpoints/latest.json` names the newest |
| `.lock` | held (`flock`) while a process trains into the directory; a second one is refused |
| `model.zip` (`vecnormalize.pkl`) | the final model (and its observation normalization) |

`--resume` continues from `checkpoints/latest.json` in the same directory:
model, replay buffer, normalization statistics, timestep count and wall time
(the random number generators are not restored, so a resumed run is not
bit-identical to an uninterrupted one). Logged rows past the checkpoint are
dropped, so the logs read as one run.

Interruption (see `rewardc.checkpoint`). Every file is written atomically
(a temporary file in the same directory, `fsync`, `os.replace`), a
checkpoint directory is renamed into place only when all its files are on
disk, and `latest.json` moves after that, so a run killed at any moment
(SIGKILL included) resumes from its last checkpoint and loses at most one
checkpoint interval. SIGINT or SIGTERM checkpoints at the next step and
stops (exit code 130 or 143, `run.json` status `interrupted`); a second
signal stops at once. `--resume` checks every checkpoint file against its
manifest before loading it: a truncated or corrupt checkpoint, `run.json`
or `latest.json` is a `RunFileError` naming the file (exit code 2 from the
command line), and nothing in the directory is written.

Reward normalization is off unless `--norm-reward` is given (with a
warning): `VecNormalize(norm_reward=True)` divides every training reward by
the running std of the discounted return, which removes the scale of the
very reward a reward study varies. Observation normalization follows the
hyperparameters' `normalize` (on for the zoo's Fetch entries).
`run.json` records what ran: `wrappers` (the training and evaluation
wrapper chains) and `normalization`.

`train(...)` is the same from Python.

SB3 loads a HER model only with an environment (it rebuilds the replay
buffer), so load `model.zip` with the same wrapped task, and its
normalization when the run used one:

    venv = DummyVecEnv([lambda: rewardc.wrap(gym.make("FetchReach-v4"), reward)])
    venv = VecNormalize.load("DIR/vecnormalize.pkl", venv); venv.training = False
    model = SAC.load("DIR/model.zip", env=venv)
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import functools
import json
import os
import platform
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, ParamSpec, TypeVar

import numpy as np

from . import _io
from . import checkpoint as _ckpt
from . import hyperparams as hyper
from ._io import RunFileError

if TYPE_CHECKING:
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from .protocols import RewardLike, RewardSpec
    from .reward import Reward

__all__ = ["EVALUATION_COLUMNS", "TrainResult", "main", "train"]

EVALUATION_COLUMNS = ("timesteps", "success_rate", "mean_reward", "std_reward", "mean_ep_length", "wall_time")
TERM_PREFIX = "rewardc/term/"


@dataclass
class TrainResult:
    """What `train` returns: where the run is and how it ended."""

    out: Path
    model_path: Path
    timesteps: int
    wall_time: float
    #: One dict per evaluation, with the keys of `EVALUATION_COLUMNS`.
    evaluations: list[dict[str, float]] = field(default_factory=list)

    @property
    def success_rate(self) -> float | None:
        """The success rate of the last evaluation."""
        return self.evaluations[-1]["success_rate"] if self.evaluations else None


# -- environments ---------------------------------------------------------------------------------


def _ensure_registered(env_id: str) -> None:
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


def _make_env(env_id: str, reward: RewardLike, her: bool) -> Monitor:
    """One training or evaluation environment: the task, with the compiled reward, under a Monitor."""
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    from .wrappers import wrap

    _ensure_registered(env_id)
    return Monitor(wrap(gym.make(env_id), reward, her=her))


def _is_goal_env(env: Any) -> bool:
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
                _io.write_text(
                    self.path,
                    "".join(f"{line}\n" for line in [self.separator.join(self.keys)] + [r + pad for r in rows]),
                )
                self.file.close()
                self.file = self.path.open("a+")
            super().write(key_values, key_excluded, step)  # no new keys left: SB3 appends the row

    return AppendingCSVOutputFormat


def _logger(out: Path, stdout: bool) -> Logger:
    from stable_baselines3.common.logger import HumanOutputFormat, Logger, TensorBoardOutputFormat

    formats = [_csv_output_format()(str(out / "progress.csv")), TensorBoardOutputFormat(str(out / "tb"))]
    if stdout:
        formats.append(HumanOutputFormat(sys.stdout))
    return Logger(folder=str(out), output_formats=formats)


def _trim_csv(path: Path, column: str, last: int) -> None:
    """Drops the rows of `path` past `last` in `column` (logged after the checkpoint resumed from), and rows a kill cut short."""
    if not path.exists():
        return
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows or column not in rows[0]:
        return
    i = rows[0].index(column)

    def keep(row: list[str]) -> bool:
        if len(row) != len(rows[0]):
            return False
        try:
            return row[i] == "" or float(row[i]) <= last
        except ValueError:
            return False

    kept = [rows[0]] + [r for r in rows[1:] if keep(r)]
    if len(kept) != len(rows):
        with _io.atomic_path(path) as tmp, tmp.open("w", newline="") as f:
            csv.writer(f, lineterminator="\n").writerows(kept)


def _read_evaluations(path: Path) -> list[dict[str, float]]:
    """The rows of `evaluations.csv` (a row a kill cut short is skipped)."""
    if not path.exists():
        return []
    rows = []
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            try:
                rows.append({k: int(float(v)) if k == "timesteps" else float(v) for k, v in row.items()})
            except (TypeError, ValueError):
                continue
    return rows


# -- callbacks ------------------------------------------------------------------------------------


def _callbacks() -> tuple[
    type[BaseCallback], Callable[..., Any], Callable[[_Run, int, _ckpt.StopRequest | None], BaseCallback]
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

        def __init__(self, run: _Run, eval_env: Any, freq: int, episodes: int):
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

        def __init__(self, run: _Run, freq: int, stop: _ckpt.StopRequest | None = None):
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


# -- the run --------------------------------------------------------------------------------------


class _Run:
    """The state of a run directory: evaluations, checkpoints, wall time."""

    def __init__(self, out: Path, keep_checkpoints: int):
        self.out = out
        self.keep = max(1, keep_checkpoints)
        self.evaluations = _read_evaluations(out / "evaluations.csv")
        self.elapsed_before = 0.0
        self.started = time.perf_counter()

    def wall_time(self) -> float:
        return self.elapsed_before + time.perf_counter() - self.started

    def add_evaluation(self, row: dict[str, float]) -> None:
        """Records an evaluation, rewriting `evaluations.csv` atomically (a kill never leaves half a row)."""
        self.evaluations.append(row)
        self.write_evaluations()

    def write_evaluations(self) -> None:
        with _io.atomic_path(self.out / "evaluations.csv") as tmp, tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=EVALUATION_COLUMNS, lineterminator="\n", extrasaction="ignore")
            writer.writeheader()
            writer.writerows(self.evaluations)

    @property
    def checkpoints(self) -> Path:
        return self.out / "checkpoints"

    def latest(self) -> _ckpt.Checkpoint | None:
        """The newest complete checkpoint (a damaged `latest.json` or manifest is a `RunFileError`)."""
        return _ckpt.read_latest(self.checkpoints)

    def checkpoint(self, model: Any) -> Path:
        """Saves a resumable checkpoint atomically and points `latest.json` at it (see `rewardc.checkpoint`)."""
        return _ckpt.save(self.checkpoints, model, self.wall_time(), self.keep).dir


def _algo_class(algo: str) -> type[OffPolicyAlgorithm]:
    if algo == "tqc":
        from sb3_contrib import TQC

        return TQC
    if algo == "ddpg":
        from .algos import EpsilonRandomDDPG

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


def _model_kwargs(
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
        from .her import RewardHerReplayBuffer

        kwargs["replay_buffer_class"] = RewardHerReplayBuffer
        kwargs["replay_buffer_kwargs"] = dict(kwargs.get("replay_buffer_kwargs") or {})
    else:
        kwargs.pop("replay_buffer_kwargs", None)
    return str(hp.get("policy", "MultiInputPolicy")), kwargs


def _git(args: Sequence[str], cwd: Path) -> str | None:
    import subprocess

    try:
        done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def _git_state(where: Path) -> dict[str, Any]:
    """The commit of the checkout `where` is in, and whether its tracked files differ from it.

    Untracked files do not make a tree dirty (run outputs are untracked); a modified or
    staged tracked file does, and `changed` lists the first of them.
    """
    root = _git(["rev-parse", "--show-toplevel"], where)
    if root is None:
        return {"commit": None, "dirty": None, "root": None}
    commit = (_git(["rev-parse", "HEAD"], where) or "").strip() or None
    status = _git(["status", "--porcelain", "--untracked-files=no"], where)
    changed = [line[3:] for line in (status or "").splitlines() if line.strip()]
    return {
        "commit": commit,
        "dirty": None if status is None else bool(changed),
        "changed": changed[:20],
        "root": root.strip(),
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def provenance() -> dict[str, Any]:
    """What a result needs to be traced: the code (git commit, dirty flag), the versions, the command, the machine."""
    return {
        "git": _git_state(Path(__file__).resolve().parent),
        "versions": _versions(),
        "command": [sys.executable, *sys.argv],
        "cwd": os.getcwd(),
        "machine": {
            "cpu": _cpu_model(),
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "hostname": platform.node(),
        },
    }


def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in (
        "rewardc",
        "numpy",
        "torch",
        "gymnasium",
        "gymnasium-robotics",
        "mujoco",
        "stable-baselines3",
        "sb3-contrib",
    ):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[dist] = metadata.version(dist)
    try:
        import rewardc

        out.setdefault("rewardc", str(getattr(rewardc, "__version__", "unknown")))
    except ImportError:  # pragma: no cover
        pass
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


def _reward_record(reward: Reward, path: Path | None) -> dict[str, Any]:
    params = getattr(reward, "params", {})
    if not isinstance(params, Mapping):
        params = {p[0]: p[-1] for p in params}
    ir = getattr(reward, "ir", None)
    if isinstance(ir, str):
        ir = json.loads(ir)
    return {
        "name": getattr(reward, "name", None),
        "path": None if path is None else str(path),
        "params": _jsonable(params),
        "ir": _jsonable(ir),
    }


def _load_reward(reward: RewardSpec, params: Mapping[str, Any] | None) -> tuple[Reward, Path | None]:
    import rewardc

    path = None
    if isinstance(reward, (str, os.PathLike)):
        path = Path(reward).resolve()
        reward = rewardc.load(path)
    if params:
        reward = reward.with_params(**dict(params))
    return reward, path


def _align_discount(reward: Reward, gamma: float, params: Mapping[str, Any] | None) -> Reward:
    """A `shaping` term, `gamma * PHI(next) - PHI(prev)`, keeps the optimal
    policy only when `gamma` is the agent's discount: set the reward's
    `gamma` param to it, unless the caller chose one (then warn on a mismatch)."""
    shaped = any(t.get("potential") is not None for t in json.loads(reward.ir)["terms"])
    if not shaped or "gamma" not in reward.params:
        return reward
    value = reward.params["gamma"]
    if isinstance(value, tuple):
        raise ValueError(f"reward `{reward.name}` declares `gamma` as a vec3: a discount is a scalar")
    current = float(value)
    if params and "gamma" in params:
        if current != gamma:
            warnings.warn(
                f"reward `{reward.name}` shapes with gamma = {current}, but the agent discounts with {gamma}: "
                "its shaping terms are not potential-based for this agent",
                stacklevel=3,
            )
        return reward
    return reward if current == gamma else reward.with_params(gamma=gamma)


_P = ParamSpec("_P")
_R = TypeVar("_R")


def _holding_run_lock(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """Runs `fn` holding the lock of its `out` directory: two processes never write one run."""

    @functools.wraps(fn)
    def locked(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        out = Path(kwargs["out"])  # type: ignore[arg-type]
        out.mkdir(parents=True, exist_ok=True)
        with _ckpt.run_lock(out):
            return fn(*args, **kwargs)

    return locked


@_holding_run_lock
def train(
    reward: RewardSpec,
    *,
    out: str | os.PathLike[str],
    env: str = "FetchReach-v4",
    algo: str = "sac",
    timesteps: int | None = None,
    seed: int = 0,
    hyperparams: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
    params: Mapping[str, Any] | None = None,
    her: bool | None = None,
    eval_freq: int = 500,
    eval_episodes: int = 10,
    checkpoint_freq: int = 5000,
    keep_checkpoints: int = 2,
    resume: bool = False,
    progress_bar: bool | None = None,
    verbose: int = 0,
    torch_threads: int | None = 1,
    device: str = "cpu",
    norm_reward: bool = False,
) -> TrainResult:
    """Trains `algo` on `env` with `reward` and writes the run to `out` (see the module doc).

    :param reward: a `rewardc.Reward`, or the path of a `.reward` file.
    :param timesteps: total environment steps (default: the hyperparameters' `n_timesteps`).
        With `resume`, the total to reach, counting the steps already done.
    :param hyperparams: a YAML file (or a mapping) of overrides of the zoo defaults.
    :param overrides: more overrides, applied after `hyperparams` (the CLI's `--hp KEY=VALUE`).
    :param params: reward param overrides (`Reward.with_params`).
    :param her: HER with `RewardHerReplayBuffer`; default: on for goal-conditioned envs.
    :param eval_freq: evaluate every this many timesteps (and at 0 and at the end); 0 only at the end.
    :param checkpoint_freq: checkpoint every this many timesteps (and at the end); 0 only at the end.
    :param torch_threads: torch threads while training (1 by default: on a shared 2-core
        machine, more threads spin-wait); None leaves torch's setting alone.
    :param norm_reward: normalize the training reward (`VecNormalize(norm_reward=True)`, the
        zoo's `normalize: true`). Off by default: it divides every reward by the running
        std of the discounted return, which removes the scale of the reward being
        studied. Observation normalization follows the hyperparameters' `normalize`.
    """
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

    algo = algo.lower()
    out = Path(out)
    reward, reward_path = _load_reward(reward, params)
    out.mkdir(parents=True, exist_ok=True)
    run = _Run(out, keep_checkpoints)
    latest = run.latest() if resume else None
    if not resume and (out / "run.json").exists():
        raise FileExistsError(
            f"{out} already holds a run; pass resume=True (--resume) to continue it, or pick another directory"
        )

    # Hyperparameters: zoo defaults, then the file, then the explicit overrides.
    file_overrides: dict[str, Any] = {}
    source = "override"
    if isinstance(hyperparams, Mapping):
        file_overrides = dict(hyperparams)
    elif hyperparams is not None:
        file_overrides = hyper.load_file(Path(hyperparams), env)
        source = str(Path(hyperparams).resolve())
    hp = hyper.resolve(env, algo, file_overrides, source=source)
    for key, value in (overrides or {}).items():
        hp = _override(hp, key, value)
    total = int(timesteps if timesteps is not None else hp["n_timesteps"])
    reward = _align_discount(reward, float(hp.get("gamma", 0.99)), params)

    probe = _make_env(env, reward, her=False)
    goal_env = _is_goal_env(probe)
    action_dim = int(np.prod(probe.action_space.shape or ()))
    probe.close()
    use_her = goal_env if her is None else bool(her)
    if use_her and not goal_env:
        raise ValueError(f"{env} is not goal-conditioned: HER needs `achieved_goal`/`desired_goal` observations")

    record = {
        "reward": _reward_record(reward, reward_path),
        "env": env,
        "algo": algo,
        "seed": seed,
        "timesteps": total,
        "her": use_her,
        "hyperparams": _jsonable(dict(hp)),
        "hyperparam_sources": dict(hp.sources),
        "norm_reward": bool(norm_reward),
        "evaluation": {"freq": eval_freq, "episodes": eval_episodes, "deterministic": True},
        "checkpoint_freq": checkpoint_freq,
        "versions": _versions(),
        "command": list(sys.argv),
        "provenance": provenance(),
    }
    if resume and (latest is not None or (out / "run.json").exists()):
        previous = _io.read_json(out / "run.json", "the run's record")
        _check_same_run(previous, record)
        record["started"] = previous.get("started")
        record["model_kwargs"] = previous.get("model_kwargs")
        record["resumed"] = [*previous.get("resumed", []), datetime.now(UTC).isoformat()]
    else:
        record["started"] = datetime.now(UTC).isoformat()
    record["status"] = "running"
    # run.json is written once the model is built or loaded: a resume from a damaged checkpoint leaves it as it was.

    old_threads = torch.get_num_threads()
    if torch_threads:
        torch.set_num_threads(torch_threads)
    try:
        venv: VecEnv = DummyVecEnv([lambda: _make_env(env, reward, her=use_her)])
        eval_venv: VecEnv = DummyVecEnv([lambda: _make_env(env, reward, her=False)])
        normalize, norm_kwargs = _normalization(hp, norm_reward)
        if resume:
            # Stale temporaries of writers a kill interrupted (this process holds the run's lock).
            _io.remove_stale_temps(out)
            _io.remove_stale_temps(run.checkpoints)
        if latest is not None:
            # Every file is verified and loaded before anything in the run directory changes.
            model, venv = _ckpt.load(latest, _algo_class(algo), venv, device=device, normalize=bool(normalize))
            run.elapsed_before = latest.wall_time
            record["resumed_from"] = [
                *list(previous.get("resumed_from", [])),
                {
                    "checkpoint": latest.dir.name,
                    "timesteps": latest.timesteps,
                    "replay_buffer": _ckpt.replay_buffer_size(model),
                    "at": record["resumed"][-1],
                },
            ]
        # Rows logged after the checkpoint (all rows, when there is none) belong to a timeline that is gone.
        if resume:
            for name, column in (("evaluations.csv", "timesteps"), ("progress.csv", "time/total_timesteps")):
                _trim_csv(out / name, column, latest.timesteps if latest is not None else -1)
            run.evaluations = _read_evaluations(out / "evaluations.csv")
        if latest is None:
            if resume and (out / "model.zip").exists():
                raise FileNotFoundError(f"{out} has no checkpoint to resume from (checkpoints/latest.json)")
            if normalize:
                venv = VecNormalize(venv, **norm_kwargs)
            policy, kwargs = _model_kwargs(hp, algo, action_dim, use_her, buffer_cap=max(total, 1))
            record["model_kwargs"] = _jsonable({k: v for k, v in kwargs.items() if k != "replay_buffer_class"})
            _write_json(out / "run.json", record)
            model = _algo_class(algo)(policy, venv, seed=seed, device=device, verbose=verbose, **kwargs)
        if normalize:
            eval_venv = VecNormalize(
                eval_venv,
                training=False,
                norm_reward=False,
                **{k: v for k, v in norm_kwargs.items() if k != "norm_reward"},
            )
        eval_venv.seed(seed + 10_000)
        record["wrappers"] = {"train": _wrapper_chain(model.get_env()), "eval": _wrapper_chain(eval_venv)}
        record["normalization"] = _normalization_record(model.get_vec_normalize_env())
        _write_json(out / "run.json", record)
        model.set_logger(_logger(out, stdout=verbose > 0))

        TermsCallback, EvaluationCallback, CheckpointCallback = _callbacks()
        evaluation = EvaluationCallback(run, eval_venv, eval_freq, eval_episodes)
        stop = _ckpt.StopRequest()
        callbacks = [TermsCallback(), evaluation, CheckpointCallback(run, checkpoint_freq, stop)]
        remaining = total - int(model.num_timesteps)
        if progress_bar is None:
            progress_bar = sys.stdout.isatty()
        if remaining > 0:
            with stop:  # SIGINT/SIGTERM: checkpoint at the next step, then stop (TrainingInterrupted)
                model.learn(
                    total_timesteps=remaining,
                    callback=callbacks,
                    reset_num_timesteps=latest is None,
                    progress_bar=progress_bar,
                )
        if not run.evaluations or int(run.evaluations[-1]["timesteps"]) != model.num_timesteps:
            evaluation.init_callback(model)
            evaluation.num_timesteps = model.num_timesteps
            evaluation.evaluate()
        run.checkpoint(model)  # a no-op when the latest checkpoint is of this step
        with _io.atomic_path(out / "model.zip") as tmp:
            model.save(tmp)
        vec_normalize = model.get_vec_normalize_env()
        if vec_normalize is not None:
            with _io.atomic_path(out / "vecnormalize.pkl") as tmp:
                vec_normalize.save(str(tmp))
        venv.close()
        eval_venv.close()
    except RunFileError:
        raise  # a damaged file of the run: nothing was written, run.json stays as it was
    except _ckpt.StopTraining:
        signum = stop.signum if stop.signum is not None else 2
        record.update(status="interrupted", wall_time=run.wall_time(), timesteps_done=int(model.num_timesteps))
        _write_json(out / "run.json", record)
        venv.close()
        eval_venv.close()
        latest_saved = run.latest()
        raise _ckpt.TrainingInterrupted(
            signum, int(model.num_timesteps), latest_saved.dir if latest_saved else None
        ) from None
    except BaseException as e:
        record["status"] = "interrupted" if isinstance(e, KeyboardInterrupt) else "failed"
        record["wall_time"] = run.wall_time()
        _write_json(out / "run.json", record)
        raise
    finally:
        torch.set_num_threads(old_threads)

    result = TrainResult(
        out=out,
        model_path=out / "model.zip",
        timesteps=int(model.num_timesteps),
        wall_time=run.wall_time(),
        evaluations=list(run.evaluations),
    )
    record.update(
        status="finished",
        finished=datetime.now(UTC).isoformat(),
        timesteps_done=result.timesteps,
        wall_time=result.wall_time,
        final_evaluation=result.evaluations[-1] if result.evaluations else None,
    )
    _write_json(out / "run.json", record)
    return result


def _normalization(hp: Mapping[str, Any], norm_reward: bool) -> tuple[bool, dict[str, Any]]:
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


def _wrapper_chain(venv: Any) -> list[str]:
    """The wrappers around the task, outermost first (vector wrappers, then the first env's gym wrappers)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

    chain: list[str] = []
    while isinstance(venv, VecEnvWrapper):
        if isinstance(venv, VecNormalize):
            chain.append(f"VecNormalize({_fmt_kwargs(_normalization_record(venv))})")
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


def _normalization_record(vec_normalize: Any) -> dict[str, Any]:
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


def _override(hp: hyper.Hyperparams, key: str, value: Any) -> hyper.Hyperparams:
    """`--hp a.b=value`: a dotted key sets a key of a mapping (`replay_buffer_kwargs.n_sampled_goal=8`)."""
    head, _, rest = key.partition(".")
    if rest:
        value = {rest: value}
    return hyper.apply(hp, {head: value}, source="--hp")


def _check_same_run(previous: Mapping[str, Any], now: Mapping[str, Any]) -> None:
    """A resume must continue the same experiment: same reward program and params, env, algo and seed."""
    for key in ("env", "algo", "seed", "her", "norm_reward"):
        if key in previous and previous.get(key) != now.get(key):
            raise ValueError(f"cannot resume: the run used {key} {previous.get(key)!r}, not {now.get(key)!r}")
    # The checkpoint carries the model's hyperparameters: different ones now would be silently ignored.
    if previous.get("hyperparams") != now.get("hyperparams"):
        old, new = previous.get("hyperparams") or {}, now.get("hyperparams") or {}
        changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        raise ValueError(f"cannot resume: the hyperparameters differ from the run's ({', '.join(changed)})")
    for key in ("ir", "params"):
        if previous.get("reward", {}).get(key) != now["reward"][key]:
            raise ValueError(f"cannot resume: the reward's {key} differs from the run's")


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    _io.write_json(path, _jsonable(data))


# -- command line ---------------------------------------------------------------------------------


def _key_value(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key.strip(), hyper.parse_value(value)


def _param_value(text: str) -> tuple[str, Any]:
    """`--param NAME=VALUE`: a number, true/false, or `x,y,z` for a vec3."""
    key, value = _key_value(text)
    if isinstance(value, str) and "," in value:
        value = tuple(float(x) for x in value.split(","))
    elif isinstance(value, list):
        value = tuple(float(x) for x in value)
    return key, value


def build_parser(prog: str = "rewardc train") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        description="Train a Stable-Baselines3 agent (with HER on goal-conditioned tasks) on a compiled reward.",
    )
    p.add_argument("reward", help="the .reward file")
    p.add_argument("--env", default="FetchReach-v4", help="Gymnasium env id (default: %(default)s)")
    p.add_argument("--algo", default="sac", choices=hyper.ALGOS, help="default: %(default)s")
    p.add_argument("--timesteps", type=int, help="total environment steps (default: the zoo's n_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="the run directory")
    p.add_argument("--hyperparams", metavar="FILE.yaml", help="overrides of the zoo defaults")
    p.add_argument(
        "--hp",
        metavar="KEY=VALUE",
        action="append",
        type=_key_value,
        default=[],
        help="one more hyperparameter override (YAML value; `a.b=v` sets key b of mapping a); repeatable",
    )
    p.add_argument(
        "--param",
        metavar="NAME=VALUE",
        action="append",
        type=_param_value,
        default=[],
        help="override a reward param (number, true/false, or x,y,z); repeatable",
    )
    her = p.add_mutually_exclusive_group()
    her.add_argument("--her", dest="her", action="store_true", default=None, help="use HER (default on goal envs)")
    her.add_argument("--no-her", dest="her", action="store_false", help="train without HER")
    p.add_argument("--eval-freq", type=int, default=500, help="evaluate every N timesteps (default: %(default)s)")
    p.add_argument("--eval-episodes", type=int, default=10, help="episodes per evaluation (default: %(default)s)")
    p.add_argument(
        "--checkpoint-freq", type=int, default=5000, help="checkpoint every N timesteps (default: %(default)s)"
    )
    p.add_argument("--keep-checkpoints", type=int, default=2, help="checkpoints to keep (default: %(default)s)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its latest checkpoint")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress-bar",
        dest="progress_bar",
        action="store_true",
        default=None,
        help="show a progress bar (default: when stdout is a terminal)",
    )
    bar.add_argument("--no-progress-bar", dest="progress_bar", action="store_false")
    p.add_argument(
        "--norm-reward",
        action="store_true",
        help="normalize the training reward (VecNormalize norm_reward); off by default: it rescales the reward being studied",
    )
    p.add_argument(
        "--torch-threads", type=int, default=1, help="torch threads (default: %(default)s; 0 = torch's choice)"
    )
    p.add_argument("--device", default="cpu", help="torch device (default: %(default)s)")
    p.add_argument("-v", "--verbose", action="count", default=0, help="print SB3's log table")
    return p


def _print_summary(result: TrainResult) -> None:
    print(f"{'timesteps':>10}  {'success':>7}  {'reward':>9}  {'wall s':>7}")
    for row in result.evaluations:
        print(
            f"{int(row['timesteps']):>10}  {row['success_rate']:>7.2f}  {row['mean_reward']:>9.2f}  {row['wall_time']:>7.1f}"
        )
    print(f"model: {result.model_path}  ({result.timesteps} timesteps, {result.wall_time:.1f} s)")


def main(argv: Sequence[str] | None = None) -> int:
    """`rewardc train ...`; `argv` excludes the program and subcommand names."""
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    _ckpt.stop_with_parent()
    try:
        result = train(
            args.reward,
            out=args.out,
            env=args.env,
            algo=args.algo,
            timesteps=args.timesteps,
            seed=args.seed,
            hyperparams=args.hyperparams,
            overrides=dict(args.hp),
            params=dict(args.param),
            her=args.her,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            keep_checkpoints=args.keep_checkpoints,
            resume=args.resume,
            progress_bar=args.progress_bar,
            verbose=args.verbose,
            torch_threads=args.torch_threads or None,
            device=args.device,
            norm_reward=args.norm_reward,
        )
    except RunFileError as e:
        _ckpt.print_error(e)
        return 2
    except (ValueError, FileExistsError, FileNotFoundError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except _ckpt.TrainingInterrupted as e:
        print(f"error: {e}", file=sys.stderr)
        print("  help: continue it with the same command and `--resume`", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:
        print(
            "error: interrupted; the latest complete checkpoint (if any) is intact: continue with `--resume`",
            file=sys.stderr,
        )
        return 130
    _print_summary(result)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
