"""The run: `train`, which trains into a run directory, and the state of that directory (`RunDirectory`).

See :mod:`rewardc.studies.train` for what the directory holds.
"""

from __future__ import annotations

import csv
import functools
import json
import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, ParamSpec, TypeVar

import numpy as np

from .. import checkpoint as _ckpt
from .. import hyperparams as hyper
from .. import records, runfiles
from ..runfiles import RunFileError
from . import sb3
from .provenance import provenance, versions

if TYPE_CHECKING:
    from ...protocols import RewardSpec
    from ...reward import Reward

__all__ = ["RunDirectory", "TrainResult", "train"]


@dataclass
class TrainResult:
    """What `train` returns: where the run is and how it ended."""

    out: Path
    model_path: Path
    timesteps: int
    wall_time: float
    #: One dict per evaluation, with the keys of `records.EVALUATION_COLUMNS`.
    evaluations: list[dict[str, float]] = field(default_factory=list)

    @property
    def success_rate(self) -> float | None:
        """The success rate of the last evaluation."""
        return self.evaluations[-1]["success_rate"] if self.evaluations else None


# -- the run --------------------------------------------------------------------------------------


class RunDirectory:
    """The state of a run directory: evaluations, checkpoints, wall time."""

    def __init__(self, out: Path, keep_checkpoints: int):
        self.out = out
        self.keep = max(1, keep_checkpoints)
        self.evaluations = records.read_evaluations(out / "evaluations.csv")
        self.elapsed_before = 0.0
        self.started = time.perf_counter()

    def wall_time(self) -> float:
        return self.elapsed_before + time.perf_counter() - self.started

    def add_evaluation(self, row: dict[str, float]) -> None:
        """Records an evaluation, rewriting `evaluations.csv` atomically (a kill never leaves half a row)."""
        self.evaluations.append(row)
        self.write_evaluations()

    def write_evaluations(self) -> None:
        records.write_evaluations(self.out / "evaluations.csv", self.evaluations)

    @property
    def checkpoints(self) -> Path:
        return self.out / "checkpoints"

    def latest(self) -> _ckpt.Checkpoint | None:
        """The newest complete checkpoint (a damaged `latest.json` or manifest is a `RunFileError`)."""
        return _ckpt.read_latest(self.checkpoints)

    def checkpoint(self, model: Any) -> Path:
        """Saves a resumable checkpoint atomically and points `latest.json` at it (see `rewardc.studies.checkpoint`)."""
        return _ckpt.save(self.checkpoints, model, self.wall_time(), self.keep).dir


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
        "params": records.jsonable(params),
        "ir": records.jsonable(ir),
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
    run = RunDirectory(out, keep_checkpoints)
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

    probe = sb3.make_env(env, reward, her=False)
    goal_env = sb3.is_goal_env(probe)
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
        "hyperparams": records.jsonable(dict(hp)),
        "hyperparam_sources": dict(hp.sources),
        "norm_reward": bool(norm_reward),
        "evaluation": {"freq": eval_freq, "episodes": eval_episodes, "deterministic": True},
        "checkpoint_freq": checkpoint_freq,
        "versions": versions(),
        "command": list(sys.argv),
        "provenance": provenance(),
    }
    if resume and (latest is not None or (out / "run.json").exists()):
        # What the earlier process wrote, through the model it was written with (a damaged file is a RunFileError).
        previous = records.read_run(out / "run.json").model_dump(exclude_unset=True)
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
        venv: VecEnv = DummyVecEnv([lambda: sb3.make_env(env, reward, her=use_her)])
        eval_venv: VecEnv = DummyVecEnv([lambda: sb3.make_env(env, reward, her=False)])
        normalize, norm_kwargs = sb3.normalization(hp, norm_reward)
        if resume:
            # Stale temporaries of writers a kill interrupted (this process holds the run's lock).
            runfiles.remove_stale_temps(out)
            runfiles.remove_stale_temps(run.checkpoints)
        if latest is not None:
            # Every file is verified and loaded before anything in the run directory changes.
            model, venv = _ckpt.load(latest, sb3.algo_class(algo), venv, device=device, normalize=bool(normalize))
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
            run.evaluations = records.read_evaluations(out / "evaluations.csv")
        if latest is None:
            if resume and (out / "model.zip").exists():
                raise FileNotFoundError(f"{out} has no checkpoint to resume from (checkpoints/latest.json)")
            if normalize:
                venv = VecNormalize(venv, **norm_kwargs)
            policy, kwargs = sb3.model_kwargs(hp, algo, action_dim, use_her, buffer_cap=max(total, 1))
            record["model_kwargs"] = records.jsonable({k: v for k, v in kwargs.items() if k != "replay_buffer_class"})
            records.write_run(out / "run.json", record)
            model = sb3.algo_class(algo)(policy, venv, seed=seed, device=device, verbose=verbose, **kwargs)
        if normalize:
            eval_venv = VecNormalize(
                eval_venv,
                training=False,
                norm_reward=False,
                **{k: v for k, v in norm_kwargs.items() if k != "norm_reward"},
            )
        eval_venv.seed(seed + 10_000)
        record["wrappers"] = {"train": sb3.wrapper_chain(model.get_env()), "eval": sb3.wrapper_chain(eval_venv)}
        record["normalization"] = sb3.normalization_record(model.get_vec_normalize_env())
        records.write_run(out / "run.json", record)
        model.set_logger(sb3.logger(out, stdout=verbose > 0))

        TermsCallback, EvaluationCallback, CheckpointCallback = sb3.callbacks()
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
        with runfiles.atomic_path(out / "model.zip") as tmp:
            model.save(tmp)
        vec_normalize = model.get_vec_normalize_env()
        if vec_normalize is not None:
            with runfiles.atomic_path(out / "vecnormalize.pkl") as tmp:
                vec_normalize.save(str(tmp))
        venv.close()
        eval_venv.close()
    except RunFileError:
        raise  # a damaged file of the run: nothing was written, run.json stays as it was
    except _ckpt.StopTraining:
        signum = stop.signum if stop.signum is not None else 2
        record.update(status="interrupted", wall_time=run.wall_time(), timesteps_done=int(model.num_timesteps))
        records.write_run(out / "run.json", record)
        venv.close()
        eval_venv.close()
        latest_saved = run.latest()
        raise _ckpt.TrainingInterrupted(
            signum, int(model.num_timesteps), latest_saved.dir if latest_saved else None
        ) from None
    except BaseException as e:
        record["status"] = "interrupted" if isinstance(e, KeyboardInterrupt) else "failed"
        record["wall_time"] = run.wall_time()
        records.write_run(out / "run.json", record)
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
    records.write_run(out / "run.json", record)
    return result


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
        with runfiles.atomic_path(path) as tmp, tmp.open("w", newline="") as f:
            csv.writer(f, lineterminator="\n").writerows(kept)
