"""`rewardc sweep`: every reward x seed, in parallel, resumable, with a machine-readable summary.

    rewardc sweep rewards/paper/*.reward --env FetchReach-v4 --seeds 3 \\
        --timesteps 5000 --out studies/reach [--jobs 2] [--backend local|ray] [--address ADDR]

Each run is one `rewardc train` process (`python -m rewardc.studies.train`, one torch
thread), so runs share nothing but the disk. The sweep directory holds:

| path | what |
| --- | --- |
| `sweep.json` | the sweep: env, algo, timesteps, seeds, training options, one entry per reward |
| `rewards/NAME.reward` | a copy of each reward as the sweep first saw it; runs train on the copy |
| `hyperparams.yaml` | a copy of `--hyperparams`, if given; runs train with the copy |
| `runs/NAME/seed_S/` | one `rewardc train` run directory (see `rewardc.studies.train`), plus `train.log` (its output) and `DONE` |
| `summary.json`, `summary.csv` | one row per run: reward, seed, status, timesteps, final success, wall time |

Resuming: rerunning the same command skips every run that has its `DONE`
marker (written only after `rewardc train` exited cleanly and its `run.json`
says `finished`), resumes every interrupted run from its latest checkpoint
(`rewardc train --resume`), and starts over a run that died before its first
checkpoint. A larger `--timesteps` extends finished runs the same way. A
reward that computes something else than when the sweep started (its checked
IR differs; edited comments do not count) is an error: a sweep is one
experiment, start another `--out` for a changed reward.

Backends. `local` (the default) runs up to `--jobs` processes at once on
this machine. `ray` submits the same runs as Ray tasks (`num_cpus=1` each)
to a cluster (`--address`, e.g. `auto` or `ray://head:10001`) or to a local
Ray instance started for the sweep; every node needs rewardc installed and
`--out` on a filesystem all nodes share, since each task reads the reward
copy and writes its run directory there.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from . import checkpoint as _ckpt
from . import records, runfiles
from .records import SUMMARY_COLUMNS, RecordError
from .runfiles import RunFileError

__all__ = [
    "SUMMARY_COLUMNS",
    "RunSpec",
    "main",
    "plan",
    "run_one",
    "summarize",
    "sweep",
]

DONE = "DONE"
#: Seconds a run waits for the lock of its directory (held by a `rewardc train` that is still ending).
LOCK_WAIT = 30.0
SWEEP_FORMAT = 1


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: everything a worker needs, as plain data (it crosses into Ray tasks)."""

    reward: str
    reward_file: str
    seed: int
    out: str
    env: str
    algo: str
    timesteps: int
    eval_freq: int
    eval_episodes: int
    checkpoint_freq: int
    hyperparams: str | None = None
    hp: tuple[str, ...] = ()
    #: `NAME=VALUE` reward param overrides (only those this reward declares)
    params: tuple[str, ...] = ()
    python: str = sys.executable
    #: normalize the training reward (`rewardc train --norm-reward`); off by default
    norm_reward: bool = False

    def command(self, resume: bool) -> list[str]:
        """The `rewardc train` command line of this run."""
        cmd = [
            self.python,
            "-m",
            "rewardc.studies.train",
            self.reward_file,
            "--env",
            self.env,
            "--algo",
            self.algo,
            "--timesteps",
            str(self.timesteps),
            "--seed",
            str(self.seed),
            "--out",
            self.out,
            "--eval-freq",
            str(self.eval_freq),
            "--eval-episodes",
            str(self.eval_episodes),
            "--checkpoint-freq",
            str(self.checkpoint_freq),
            "--torch-threads",
            "1",
            "--no-progress-bar",
        ]
        if self.hyperparams:
            cmd += ["--hyperparams", self.hyperparams]
        for kv in self.hp:
            cmd += ["--hp", kv]
        for kv in self.params:
            cmd += ["--param", kv]
        if self.norm_reward:
            cmd.append("--norm-reward")
        if resume:
            cmd.append("--resume")
        return cmd


# -- one run ---------------------------------------------------------------------------------------


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        data: dict[str, Any] = json.loads(path.read_text())
        return data
    except (OSError, ValueError):
        return None


def _write_json(path: Path, data: Any) -> None:
    runfiles.write_json(path, data)


def _read_sweep(out: Path) -> dict[str, Any] | None:
    """`sweep.json` (None before the sweep's first plan); a damaged one is a `RunFileError`, never overwritten."""
    path = out / "sweep.json"
    return records.read_sweep(path).model_dump(exclude_unset=True) if path.exists() else None


# The `rewardc train` processes of this sweep that are running (local backend), to pass an interrupt on to.
_children: set[subprocess.Popen[bytes]] = set()
_children_lock = threading.Lock()
_stopping = threading.Event()


def _interrupt_children() -> None:
    """Asks every running training process to checkpoint and stop (SIGINT), and no new one to start."""
    _stopping.set()
    with _children_lock:
        running = [p for p in _children if p.poll() is None]
    for proc in running:
        proc.send_signal(signal.SIGINT)


def _evaluations(run_dir: Path) -> list[dict[str, float]]:
    try:
        return records.read_evaluations(run_dir / "evaluations.csv")
    except RecordError:
        return []  # not a run's file: the run has no evaluations yet


def _run_record(run_dir: Path) -> dict[str, Any]:
    """The run's `run.json` as `rewardc train` wrote it; {} when there is none yet (or a kill left it damaged)."""
    try:
        return records.read_run(run_dir / "run.json").model_dump(exclude_unset=True)
    except RunFileError:
        return {}


def run_state(run_dir: Path, timesteps: int) -> str:
    """`done` (skip), `resume` (continue from a checkpoint), or `fresh` (start, or start over)."""
    done = _read_json(run_dir / DONE)
    if done is not None and int(done.get("timesteps_done", -1)) >= timesteps:
        return "done"
    if (run_dir / "checkpoints" / "latest.json").exists():
        return "resume"
    return "fresh"


def run_one(spec: RunSpec | Mapping[str, Any]) -> dict[str, Any]:
    """Runs (or resumes, or skips) one run in a `rewardc train` subprocess; returns its summary row.

    Safe to call from threads and from Ray tasks: all state is in the run directory.
    """
    if not isinstance(spec, RunSpec):
        spec = RunSpec(**{**spec, "hp": tuple(spec.get("hp", ())), "params": tuple(spec.get("params", ()))})
    run_dir = Path(spec.out)
    state = run_state(run_dir, spec.timesteps)
    if state == "done":
        return _row(spec, run_dir, skipped=True)
    if _stopping.is_set():
        return _row(spec, run_dir)
    if run_dir.exists():
        # Not while a `rewardc train` still writes the run: one a killed sweep left running holds its
        # lock, and a process just killed holds it for a moment while the kernel tears it down.
        try:
            with _ckpt.run_lock(run_dir, wait=LOCK_WAIT):
                if state == "fresh":
                    # Died before its first checkpoint: nothing to resume, and its partial logs would be appended to.
                    shutil.rmtree(run_dir)
        except RunFileError as e:
            row = _row(spec, run_dir, exit_code=2)
            row["error"] = str(e)
            return row
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / DONE).unlink(missing_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env.setdefault("PYTHONUNBUFFERED", "1")
    env[_ckpt.PARENT_PID] = str(os.getpid())  # the run checkpoints and stops if this process dies
    # The child imports the same rewardc as this process (a source checkout, a Ray worker's runtime env).
    package_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in [package_root, env.get("PYTHONPATH", "")] if p)
    cmd = spec.command(resume=state == "resume")
    with (run_dir / "train.log").open("a") as log:
        log.write(f"\n# {datetime.now(UTC).isoformat()} {' '.join(cmd)}\n")
        log.flush()
        # In a process group of its own: a terminal's Ctrl-C reaches the sweep only, which passes one
        # SIGINT on (`_interrupt_children`). Had the run got the terminal's too, the two would count as
        # one only if they came within `StopRequest.DEBOUNCE`, which a loaded machine can exceed.
        proc = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=env, stdin=subprocess.DEVNULL, process_group=0
        )
        with _children_lock:
            _children.add(proc)
        if _stopping.is_set():  # interrupted while this one was starting
            proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait()
        finally:
            with _children_lock:
                _children.discard(proc)
    record = _run_record(run_dir)
    if code == 0 and record.get("status") == "finished":
        _write_json(
            run_dir / DONE,
            {
                "timesteps_done": record.get("timesteps_done"),
                "wall_time": record.get("wall_time"),
                "final_evaluation": record.get("final_evaluation"),
                "finished": record.get("finished"),
            },
        )
    return _row(spec, run_dir, exit_code=code)


def _row(
    spec: RunSpec, run_dir: Path, skipped: bool = False, exit_code: int | None = None, running: bool = False
) -> dict[str, Any]:
    """The summary row of a run, from what its directory holds (`running`: the caller knows it is in flight)."""
    record = _run_record(run_dir)
    evaluations = _evaluations(run_dir)
    done = (run_dir / DONE).exists()
    if done and run_state(run_dir, spec.timesteps) == "done":
        status = "finished"
    elif not run_dir.exists() or not record:
        status = "pending"
    elif record.get("status") == "interrupted":
        status = "interrupted"  # stopped by a signal after a checkpoint: the next sweep resumes it
    elif record.get("status") == "failed" or (exit_code not in (None, 0)):
        status = "failed"
    elif running:
        status = "running"
    elif record.get("status") == "running":
        status = "interrupted" if exit_code is None else "failed"
    else:
        status = "incomplete"
    wall = record.get("wall_time")
    if wall is None and evaluations:
        wall = evaluations[-1].get("wall_time")
    steps_done = record.get("timesteps_done")
    if steps_done is None and evaluations:
        steps_done = int(evaluations[-1]["timesteps"])
    success = [e["success_rate"] for e in evaluations if e.get("success_rate") == e.get("success_rate")]
    row = {
        "reward": spec.reward,
        "seed": spec.seed,
        "status": status,
        "timesteps": spec.timesteps,
        "timesteps_done": steps_done,
        "final_success": success[-1] if success else None,
        "best_success": max(success) if success else None,
        "wall_time": wall,
        "steps_per_second": (steps_done / wall) if steps_done and wall else None,
        "dir": str(run_dir),
    }
    if skipped:
        row["skipped"] = True
    if exit_code not in (None, 0):
        row["exit_code"] = exit_code
        row["log"] = str(run_dir / "train.log")
    return row


# -- planning --------------------------------------------------------------------------------------


def _compile(path: Path) -> Any:
    """The compiled reward of a file (a `CompileError` names the file's problems)."""
    import rewardc

    return rewardc.load(path)


def _own_params(params: Sequence[str], declared: set[str]) -> tuple[str, ...]:
    """The `NAME=VALUE` overrides whose NAME the reward declares."""
    return tuple(kv for kv in params if kv.partition("=")[0].strip() in declared)


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def plan(
    rewards: Sequence[str | os.PathLike[str]],
    *,
    out: str | os.PathLike[str],
    env: str,
    seeds: int | Sequence[int],
    timesteps: int,
    algo: str = "sac",
    eval_freq: int = 500,
    eval_episodes: int = 10,
    checkpoint_freq: int | None = None,
    hyperparams: str | os.PathLike[str] | None = None,
    hp: Sequence[str] = (),
    params: Sequence[str] = (),
    norm_reward: bool = False,
    study: Any = None,
) -> list[RunSpec]:
    """Writes (or extends) `out/sweep.json` and the reward copies; returns the runs, reward-major.

    `params` (`NAME=VALUE`) override reward params, for each reward that declares
    NAME (e.g. `gamma=0.98` for the shaped rewards when training with that discount).
    Calling it again with more rewards or seeds adds them to the sweep; a
    different env or algo, or a reward whose source changed, is a `ValueError`.
    """
    out = Path(out).resolve()
    seed_list = list(range(seeds)) if isinstance(seeds, int) else [int(s) for s in seeds]
    if not rewards:
        raise ValueError("give at least one reward file")
    if not seed_list:
        raise ValueError("give at least one seed")
    if checkpoint_freq is None:
        # A handful of checkpoints per run: each holds the replay buffer, which costs time to write.
        checkpoint_freq = max(eval_freq, (timesteps // 4 // max(eval_freq, 1)) * max(eval_freq, 1))
    (out / "rewards").mkdir(parents=True, exist_ok=True)
    meta = _read_sweep(out) or {}
    settings = {"env": env, "algo": algo, "norm_reward": bool(norm_reward)}
    for key, value in settings.items():
        if meta.get(key) not in (None, value):
            raise ValueError(f"{out} is a sweep with {key} `{meta[key]}`, not `{value}`; use another --out")
    known: dict[str, Any] = dict(meta.get("rewards", {}))
    names: list[str] = []
    for path in map(Path, rewards):
        text = path.read_text()
        reward = _compile(path)
        name, declared = str(reward.name), set(reward.params)
        if name in names:
            raise ValueError(f"two reward files declare `reward {name}`; a sweep needs distinct names")
        copy = out / "rewards" / f"{name}.reward"
        # Changed means computing something else (the checked IR, params included, differs): comments don't count.
        if copy.exists() and _compile(copy).ir != reward.ir:
            raise ValueError(
                f"reward `{name}` ({path}) differs from the one this sweep started with ({copy}); "
                "a changed reward is a new experiment: use another --out"
            )
        if not copy.exists():
            copy.write_text(text)
        own = list(_own_params(params, declared))
        if name in known and known[name].get("params", []) != own:
            raise ValueError(
                f"reward `{name}` ran with params {known[name].get('params', [])} in this sweep, not {own}"
            )
        known[name] = {
            "source": str(path.resolve()),
            "file": str(copy),
            "sha256": known.get(name, {}).get("sha256", _digest(text)),  # of the copy's text
            "params": own,
        }
        names.append(name)
    hp_file = _hyperparams_copy(out, hyperparams, meta.get("hyperparams"))
    if list(meta.get("hp", hp)) != list(hp):
        raise ValueError(f"{out} is a sweep with --hp {meta['hp']}, not {list(hp)}; use another --out")
    all_seeds = sorted(set(meta.get("seeds", [])) | set(seed_list))
    meta.update(
        format=SWEEP_FORMAT,
        env=env,
        algo=algo,
        timesteps=max(int(timesteps), int(meta.get("timesteps", 0))),
        seeds=all_seeds,
        eval_freq=eval_freq,
        eval_episodes=eval_episodes,
        checkpoint_freq=checkpoint_freq,
        hyperparams=hp_file,
        hp=list(hp),
        norm_reward=bool(norm_reward),
        rewards=known,
        order=list(dict.fromkeys([*meta.get("order", []), *names])),
    )
    meta.setdefault("created", datetime.now(UTC).isoformat())
    if study is not None:
        meta["study"] = {"file": str(study.path), "sha256": study.sha256(), "name": study.name}
    records.write_sweep(out / "sweep.json", meta)
    return [
        RunSpec(
            reward=name,
            reward_file=known[name]["file"],
            seed=seed,
            out=str(out / "runs" / name / f"seed_{seed}"),
            env=env,
            algo=algo,
            timesteps=int(timesteps),
            eval_freq=eval_freq,
            eval_episodes=eval_episodes,
            checkpoint_freq=checkpoint_freq,
            hyperparams=meta["hyperparams"],
            hp=tuple(hp),
            params=tuple(known[name]["params"]),
            norm_reward=bool(norm_reward),
        )
        for name in names
        for seed in seed_list
    ]


def _hyperparams_copy(out: Path, given: str | os.PathLike[str] | None, recorded: str | None) -> str | None:
    """`out/hyperparams.yaml`, a copy of `--hyperparams` (what the runs read); a different file is an error."""
    if given is None:
        if recorded:
            raise ValueError(f"{out} is a sweep with --hyperparams {recorded}; give it again, or use another --out")
        return None
    text = Path(given).read_text()
    copy = out / "hyperparams.yaml"
    before = Path(recorded) if recorded else None
    if before is not None and before.exists() and before.read_text() != text:
        raise ValueError(
            f"--hyperparams {given} differs from the file this sweep started with ({before}); use another --out"
        )
    if not copy.exists():
        copy.write_text(text)
    return str(copy)


def _all_specs(out: Path) -> list[RunSpec]:
    """Every run `sweep.json` knows of (all rewards x all seeds)."""
    meta = _read_sweep(out)
    if meta is None:
        raise FileNotFoundError(f"{out} is not a sweep directory (no sweep.json)")
    return [
        RunSpec(
            reward=name,
            reward_file=meta["rewards"][name]["file"],
            seed=seed,
            out=str(out / "runs" / name / f"seed_{seed}"),
            env=meta["env"],
            algo=meta["algo"],
            timesteps=int(meta["timesteps"]),
            eval_freq=int(meta["eval_freq"]),
            eval_episodes=int(meta["eval_episodes"]),
            checkpoint_freq=int(meta["checkpoint_freq"]),
            hyperparams=meta.get("hyperparams"),
            hp=tuple(meta.get("hp", ())),
            params=tuple(meta["rewards"][name].get("params", ())),
            norm_reward=bool(meta.get("norm_reward", False)),
        )
        for name in meta.get("order", list(meta["rewards"]))
        for seed in meta["seeds"]
    ]


def summarize(
    out: str | os.PathLike[str], rows: Iterable[Mapping[str, Any]] = (), running: Iterable[tuple[str, int]] = ()
) -> dict[str, Any]:
    """Writes `summary.json` and `summary.csv` for every run of the sweep in `out`, and returns the summary.

    `rows` (fresh results, e.g. with exit codes) take precedence over what the directories say;
    `running` names the `(reward, seed)` runs in flight.
    """
    out = Path(out).resolve()
    meta = _read_sweep(out) or {}
    fresh = {(r["reward"], r["seed"]): dict(r) for r in rows}
    flying = set(running)
    runs = [
        fresh.get((s.reward, s.seed)) or _row(s, Path(s.out), running=(s.reward, s.seed) in flying)
        for s in _all_specs(out)
    ]
    counts: dict[str, int] = {}
    for r in runs:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    summary = {
        "sweep": {k: meta.get(k) for k in ("env", "algo", "timesteps", "seeds", "eval_freq", "eval_episodes")},
        "rewards": meta.get("order", []),
        "counts": counts,
        "updated": datetime.now(UTC).isoformat(),
        "runs": runs,
    }
    records.write_summary(out, summary)
    return summary


# -- backends --------------------------------------------------------------------------------------


def _run_local(specs: Sequence[RunSpec], jobs: int, on_done: Callable[[dict[str, Any]], None]) -> list[dict[str, Any]]:
    results = []
    _stopping.clear()
    pool = ThreadPoolExecutor(max_workers=max(1, jobs))
    futures = [pool.submit(run_one, s) for s in specs]
    try:
        for fut in as_completed(futures):
            row = fut.result()
            results.append(row)
            on_done(row)
    except BaseException:
        # Interrupted (or failed): start no more runs, let the running ones checkpoint and stop.
        for fut in futures:
            fut.cancel()
        _interrupt_children()
        raise
    finally:
        pool.shutdown(wait=True)
        _stopping.clear()
    return results


def _run_ray(
    specs: Sequence[RunSpec], address: str | None, jobs: int | None, on_done: Callable[[dict[str, Any]], None]
) -> list[dict[str, Any]]:
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the install
        raise RuntimeError(
            "the ray backend needs Ray: pip install -r python/requirements-ray.txt -c python/requirements.txt"
        ) from e
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        # By reference to the installed module, also when this one runs as `python -m rewardc.studies.sweep`
        # (`__main__`, whose functions Ray would pickle by value, with this process's locks).
        from rewardc.studies.sweep import run_one as run_one_task

        task = ray.remote(num_cpus=1, max_retries=0)(run_one_task)
        pending = {task.remote(asdict(s)): s for s in specs}
        results = []
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                spec = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception as e:  # a task that died (node lost, ...) is a failed run, not a failed sweep
                    row = _row(spec, Path(spec.out), exit_code=-1)
                    row["error"] = f"{type(e).__name__}: {e}"
                results.append(row)
                on_done(row)
        return results
    finally:
        if started:
            ray.shutdown()


def sweep(
    rewards: Sequence[str | os.PathLike[str]],
    *,
    out: str | os.PathLike[str],
    env: str = "FetchReach-v4",
    seeds: int | Sequence[int] = 3,
    timesteps: int = 5000,
    algo: str = "sac",
    jobs: int | None = None,
    backend: str = "local",
    address: str | None = None,
    eval_freq: int = 500,
    eval_episodes: int = 10,
    checkpoint_freq: int | None = None,
    hyperparams: str | os.PathLike[str] | None = None,
    hp: Sequence[str] = (),
    params: Sequence[str] = (),
    verbose: bool = True,
    norm_reward: bool = False,
    study: Any = None,
) -> dict[str, Any]:
    """Runs every reward x seed (see the module doc) and returns the summary (`summary.json`)."""
    specs = plan(
        rewards,
        out=out,
        env=env,
        seeds=seeds,
        timesteps=timesteps,
        algo=algo,
        eval_freq=eval_freq,
        eval_episodes=eval_episodes,
        checkpoint_freq=checkpoint_freq,
        hyperparams=hyperparams,
        hp=hp,
        params=params,
        norm_reward=norm_reward,
        study=study,
    )
    out = Path(out).resolve()
    jobs = jobs or os.cpu_count() or 1
    lock = threading.Lock()
    results: list[dict[str, Any]] = []
    # Seed-major: every reward's seed 0, then every reward's seed 1, ... so that a sweep stopped
    # early holds complete, paired seeds (the same seeds for every reward).
    seed_rank = {seed: i for i, seed in enumerate(dict.fromkeys(s.seed for s in specs))}
    todo = sorted(
        (s for s in specs if run_state(Path(s.out), s.timesteps) != "done"),
        key=lambda s: seed_rank[s.seed],
    )
    started = time.perf_counter()

    def say(text: str) -> None:
        if verbose:
            print(text, flush=True)

    say(
        f"sweep {out}: {len(specs)} runs, {len(specs) - len(todo)} already finished, "
        f"{len(todo)} to run on {backend} ({jobs if backend == 'local' or not address else 'cluster'} at a time)"
    )

    in_flight = {(s.reward, s.seed) for s in todo}

    def on_done(row: dict[str, Any]) -> None:
        with lock:
            results.append(row)
            in_flight.discard((row["reward"], row["seed"]))
            summarize(out, results, running=in_flight)
            success = row["final_success"]
            say(
                f"  [{len(results)}/{len(todo)}] {row['reward']} seed {row['seed']}: {row['status']}"
                + (f", success {success:.2f}" if success is not None else "")
                + (f", {row['wall_time']:.0f} s" if row.get("wall_time") else "")
                + (f": {row['error']}" if row.get("error") else "")
                + (f" (see {row['log']})" if row.get("log") else "")
            )

    summarize(out)
    if todo:
        if backend == "local":
            _run_local(todo, jobs, on_done)
        elif backend == "ray":
            _run_ray(todo, address, None if address else jobs, on_done)
        else:
            raise ValueError(f"unknown backend `{backend}`; use `local` or `ray`")
    summary = summarize(out, results)
    say(
        f"done in {time.perf_counter() - started:.0f} s: "
        + ", ".join(f"{n} {k}" for k, n in sorted(summary["counts"].items()))
        + f"; summary in {out / 'summary.json'}"
    )
    return summary


def study_arguments(study: Any, out: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The `sweep`/`plan` arguments of a `rewardc.studies.study.Study` (results in the study's directory unless `out`).

    The study's `[hyperparameters]` become `OUT/hyperparams.yaml`, the file every run reads.
    """
    target = Path(out) if out is not None else study.dir
    target.mkdir(parents=True, exist_ok=True)
    hyperparams = None
    if study.hyperparameters:
        hyperparams = target / ".study-hyperparams.yaml"
        hyperparams.write_text(study.hyperparams_yaml())
    return dict(
        rewards=[str(p) for p in study.reward_files()],
        out=str(target),
        env=study.env,
        seeds=list(study.seeds),
        timesteps=study.timesteps,
        algo=study.algo,
        eval_freq=study.evaluation.freq,
        eval_episodes=study.evaluation.episodes,
        checkpoint_freq=study.checkpoint_freq,
        hyperparams=None if hyperparams is None else str(hyperparams),
        params=list(study.params),
        norm_reward=study.norm_reward,
        study=study,
    )


# -- command line ----------------------------------------------------------------------------------


def build_parser(prog: str = "rewardc sweep") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        description="Train every reward with every seed (one `rewardc train` process each), resumably.",
    )
    p.add_argument("rewards", nargs="*", metavar="REWARD", help=".reward files (not with --study)")
    p.add_argument(
        "--study",
        metavar="FILE",
        help="run the study file (study.toml: rewards, env, algo, seeds, budget, "
        "evaluation, hyperparameters); results go next to it unless --out",
    )
    p.add_argument("--env", default="FetchReach-v4", help="Gymnasium env id (default: %(default)s)")
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..K-1 per reward (default: %(default)s)")
    p.add_argument("--seed-list", type=lambda s: [int(x) for x in s.split(",")], help="explicit seeds, e.g. 3,4")
    p.add_argument("--timesteps", type=int, help="environment steps per run (required without --study)")
    p.add_argument("--out", help="the sweep directory (required without --study)")
    p.add_argument(
        "--norm-reward",
        action="store_true",
        help="normalize the training reward (off by default: it rescales the reward being studied)",
    )
    p.add_argument("--algo", default="sac", choices=("sac", "td3", "ddpg", "tqc"), help="default: %(default)s")
    p.add_argument("--jobs", type=int, help="runs at once (default: the number of CPUs)")
    p.add_argument("--backend", default="local", choices=("local", "ray"), help="default: %(default)s")
    p.add_argument("--address", help="Ray cluster address (`auto`, `ray://host:10001`); default: a local Ray instance")
    p.add_argument("--eval-freq", type=int, default=500, help="evaluate every N timesteps (default: %(default)s)")
    p.add_argument("--eval-episodes", type=int, default=10, help="episodes per evaluation (default: %(default)s)")
    p.add_argument("--checkpoint-freq", type=int, help="checkpoint every N timesteps (default: about 4 per run)")
    p.add_argument("--hyperparams", metavar="FILE.yaml", help="hyperparameter overrides for every run")
    p.add_argument("--hp", metavar="KEY=VALUE", action="append", default=[], help="one more override (repeatable)")
    p.add_argument(
        "--param",
        metavar="NAME=VALUE",
        action="append",
        default=[],
        help="override a reward param in every reward that declares it (repeatable), e.g. gamma=0.98",
    )
    p.add_argument("--dry-run", action="store_true", help="print the runs and their state, run nothing")
    p.add_argument("-q", "--quiet", action="store_true")
    return p


def _terminate_as_interrupt() -> None:
    """SIGTERM stops the sweep as Ctrl-C does: its runs checkpoint and stop, and a rerun resumes them."""

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, interrupt)


def main(argv: Sequence[str] | None = None) -> int:
    """`rewardc sweep ...`; `argv` excludes the program and subcommand names."""
    _terminate_as_interrupt()
    try:
        return _main(argv)
    except RunFileError as e:
        _ckpt.print_error(e)
        return 2
    except (ValueError, FileNotFoundError, RuntimeError) as e:  # a `StudyError` is a `ValueError`
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: rerun the same command to resume", file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    seeds = args.seed_list if args.seed_list else args.seeds
    if args.study:
        return _main_study(args)
    if not args.rewards or args.timesteps is None or not args.out:
        parser.error("give REWARD files, --timesteps and --out, or --study FILE")
    if args.norm_reward:
        print(
            "warning: --norm-reward divides every training reward by the running std of the discounted return, "
            "which rescales the reward being studied",
            file=sys.stderr,
        )
    if args.dry_run:
        specs = plan(
            args.rewards,
            out=args.out,
            env=args.env,
            seeds=seeds,
            timesteps=args.timesteps,
            algo=args.algo,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            hyperparams=args.hyperparams,
            hp=args.hp,
            params=args.param,
            norm_reward=args.norm_reward,
        )
        for s in specs:
            print(f"{run_state(Path(s.out), s.timesteps):>6}  {' '.join(s.command(resume=False)[1:])}")
        return 0
    summary = sweep(
        args.rewards,
        out=args.out,
        env=args.env,
        seeds=seeds,
        timesteps=args.timesteps,
        algo=args.algo,
        jobs=args.jobs,
        backend=args.backend,
        address=args.address,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        hyperparams=args.hyperparams,
        hp=args.hp,
        params=args.param,
        verbose=not args.quiet,
        norm_reward=args.norm_reward,
    )
    return 0 if all(r["status"] == "finished" for r in summary["runs"]) else 1


def _main_study(args: argparse.Namespace) -> int:
    from .study import Study

    conflicting = [
        flag
        for flag, value in (
            ("REWARD", args.rewards),
            ("--timesteps", args.timesteps),
            ("--seed-list", args.seed_list),
            ("--eval-freq", args.eval_freq != 500),
            ("--eval-episodes", args.eval_episodes != 10),
            ("--hyperparams", args.hyperparams),
            ("--hp", args.hp),
            ("--param", args.param),
            ("--norm-reward", args.norm_reward),
            ("--checkpoint-freq", args.checkpoint_freq),
        )
        if value
    ]
    if conflicting:
        print(
            f"error: {', '.join(conflicting)} cannot be combined with --study: the study file says it "
            "(edit the file, or start another study)",
            file=sys.stderr,
        )
        return 2
    study = Study.load(args.study)
    kwargs = study_arguments(study, args.out)
    if study.norm_reward:
        print(
            "warning: this study normalizes the training reward, which rescales the reward being studied",
            file=sys.stderr,
        )
    estimate = study.estimate_seconds()
    if estimate is not None and not args.quiet:
        print(
            f"study {study.name}: {len(study.rewards)} rewards x {len(study.seeds)} seeds x "
            f"{study.timesteps} steps; budgeted at {estimate / 60:.0f} min "
            f"({study.budget.steps_per_second:g} steps/s per run, {study.budget.jobs} at a time)"
        )
    if args.dry_run:
        kwargs.pop("study")
        specs = plan(**kwargs, study=study)
        for s in specs:
            print(f"{run_state(Path(s.out), s.timesteps):>6}  {' '.join(s.command(resume=False)[1:])}")
        return 0
    jobs = args.jobs or (study.budget.jobs if args.backend == "local" else None)
    summary = sweep(**kwargs, jobs=jobs, backend=args.backend, address=args.address, verbose=not args.quiet)
    return 0 if all(r["status"] == "finished" for r in summary["runs"]) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
