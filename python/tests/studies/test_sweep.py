"""`rewardc sweep` on the local backend: real (tiny) training runs, skipping finished runs, resuming killed ones."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import kill_processes_mentioning
from rewardc.studies import sweep as sw

REPO = Path(__file__).resolve().parents[3]
VANILLA = REPO / "rewards" / "paper" / "vanilla.reward"
AXES_CODE = REPO / "rewards" / "paper-code" / "axes_priority.reward"
# A budget that trains (learning starts after 2 episodes) but takes seconds: 4 evaluations, 2 checkpoints.
TINY = [
    "--timesteps",
    "400",
    "--eval-freq",
    "100",
    "--eval-episodes",
    "2",
    "--checkpoint-freq",
    "200",
    "--hp",
    "learning_starts=100",
    "--hp",
    "buffer_size=1000",
]


def _sweep_cmd(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "rewardc",
        "sweep",
        str(VANILLA),
        str(AXES_CODE),
        "--env",
        "FetchReach-v4",
        "--seeds",
        "1",
        "--jobs",
        "2",
        "--out",
        str(out),
        *TINY,
        *extra,
    ]


def _env() -> dict[str, str]:
    import rewardc

    root = str(Path(rewardc.__file__).resolve().parents[1])
    return dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p))


def _timesteps(run: Path) -> list[int]:
    with (run / "evaluations.csv").open() as f:
        return [int(float(r["timesteps"])) for r in csv.DictReader(f)]


@pytest.mark.slow
def test_sweep_runs_every_reward_skips_finished_and_resumes_killed(tmp_path):
    out = tmp_path / "sweep"
    runs = {
        "vanilla": out / "runs" / "vanilla" / "seed_0",
        "axes_priority_code": out / "runs" / "axes_priority_code" / "seed_0",
    }

    # 1. Start the sweep and kill it (the sweep and its training processes) once a run has checkpointed.
    proc = subprocess.Popen(
        _sweep_cmd(out), env=_env(), start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.monotonic() + 240
        while not any((r / "checkpoints" / "latest.json").exists() for r in runs.values()):
            assert proc.poll() is None, "the sweep ended before any checkpoint"
            assert time.monotonic() < deadline, "no checkpoint within 240 s"
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        kill_processes_mentioning([str(out)])  # its runs, each in a process group of its own
        proc.wait()
    killed = [name for name, r in runs.items() if not (r / sw.DONE).exists()]
    assert killed, "the kill came too late to interrupt any run"
    resumable = [n for n in killed if sw.run_state(runs[n], 400) == "resume"]
    assert resumable
    summary = sw.summarize(out)
    assert {r["status"] for r in summary["runs"] if r["reward"] in resumable} == {"interrupted"}

    # 2. Rerun: every run finishes; the killed ones continue from their checkpoint.
    summary = sw.sweep(
        [VANILLA, AXES_CODE],
        out=out,
        env="FetchReach-v4",
        seeds=1,
        jobs=2,
        timesteps=400,
        eval_freq=100,
        eval_episodes=2,
        checkpoint_freq=200,
        hp=["learning_starts=100", "buffer_size=1000"],
        verbose=False,
    )
    assert [r["status"] for r in summary["runs"]] == ["finished", "finished"]
    for name in resumable:
        record = json.loads((runs[name] / "run.json").read_text())
        assert record["resumed"], "a resumed run records when it resumed"
        assert "--resume" in (runs[name] / "train.log").read_text()
    for r in runs.values():
        steps = _timesteps(r)
        assert steps == sorted(set(steps)) and steps[-1] == 400  # one row per evaluation, no duplicates
        assert (r / "model.zip").exists() and (r / sw.DONE).exists()

    # 3. Rerun again: nothing trains (no run is started: a started run appends to its train.log).
    marks = {n: ((r / sw.DONE).stat().st_mtime, (r / "train.log").read_bytes()) for n, r in runs.items()}
    again = sw.sweep(
        [VANILLA, AXES_CODE],
        out=out,
        env="FetchReach-v4",
        seeds=1,
        timesteps=400,
        eval_freq=100,
        eval_episodes=2,
        checkpoint_freq=200,
        hp=["learning_starts=100", "buffer_size=1000"],
        verbose=False,
    )
    assert all(r["status"] == "finished" for r in again["runs"])
    assert marks == {n: ((r / sw.DONE).stat().st_mtime, (r / "train.log").read_bytes()) for n, r in runs.items()}

    # 4. The summary, as JSON and CSV.
    data = json.loads((out / "summary.json").read_text())
    assert data["counts"] == {"finished": 2} and data["sweep"]["env"] == "FetchReach-v4"
    for row in data["runs"]:
        assert row["timesteps_done"] == 400 and 0.0 <= row["final_success"] <= 1.0 and row["wall_time"] > 0
    with (out / "summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["reward"], r["seed"], r["status"]) for r in rows] == [
        ("vanilla", "0", "finished"),
        ("axes_priority_code", "0", "finished"),
    ]


def _fake_run(run: Path, *, checkpoint: bool, done: int | None = None) -> None:
    run.mkdir(parents=True)
    (run / "run.json").write_text(json.dumps({"status": "running"}))
    (run / "evaluations.csv").write_text("timesteps,success_rate,wall_time\n0,0.0,1.0\n")
    if checkpoint:
        (run / "checkpoints").mkdir()
        (run / "checkpoints" / "latest.json").write_text(json.dumps({"timesteps": 200, "dir": "step_200"}))
    if done is not None:
        (run / sw.DONE).write_text(json.dumps({"timesteps_done": done}))


def test_run_state(tmp_path):
    _fake_run(tmp_path / "a", checkpoint=True)
    _fake_run(tmp_path / "b", checkpoint=False)  # died before its first checkpoint: start over
    _fake_run(tmp_path / "c", checkpoint=True, done=400)
    assert sw.run_state(tmp_path / "a", 400) == "resume"
    assert sw.run_state(tmp_path / "b", 400) == "fresh"
    assert sw.run_state(tmp_path / "c", 400) == "done"
    assert sw.run_state(tmp_path / "c", 800) == "resume"  # a larger budget extends a finished run
    assert sw.run_state(tmp_path / "missing", 400) == "fresh"


def test_plan_layout_and_guards(tmp_path):
    specs = sw.plan([VANILLA, AXES_CODE], out=tmp_path, env="FetchReach-v4", seeds=2, timesteps=1000, eval_freq=100)
    assert [(s.reward, s.seed) for s in specs] == [
        ("vanilla", 0),
        ("vanilla", 1),
        ("axes_priority_code", 0),
        ("axes_priority_code", 1),
    ]
    assert specs[0].out == str(tmp_path.resolve() / "runs" / "vanilla" / "seed_0")
    assert (tmp_path / "rewards" / "vanilla.reward").read_text() == VANILLA.read_text()
    cmd = specs[1].command(resume=True)
    assert cmd[1:4] == ["-m", "rewardc.studies.train", str(tmp_path.resolve() / "rewards" / "vanilla.reward")]
    assert cmd[cmd.index("--seed") + 1] == "1" and cmd[-1] == "--resume"
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["order"] == ["vanilla", "axes_priority_code"] and meta["seeds"] == [0, 1]
    assert meta["checkpoint_freq"] == 200  # about four checkpoints per run

    changed = tmp_path / "vanilla.reward"
    changed.write_text(VANILLA.read_text().replace("param threshold = 0.05", "param threshold = 0.04"))
    with pytest.raises(ValueError, match="differs from the one this sweep started with"):
        sw.plan([changed], out=tmp_path, env="FetchReach-v4", seeds=1, timesteps=1000)
    with pytest.raises(ValueError, match="sweep with env `FetchReach-v4`"):
        sw.plan([VANILLA], out=tmp_path, env="FetchPush-v4", seeds=1, timesteps=1000)
    with pytest.raises(ValueError, match="distinct names"):
        sw.plan([VANILLA, VANILLA], out=tmp_path / "other", env="FetchReach-v4", seeds=1, timesteps=1000)


def test_cli_dry_run_lists_runs(tmp_path):
    import rewardc.cli

    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rewardc",
            "sweep",
            str(VANILLA),
            "--seeds",
            "2",
            "--timesteps",
            "1000",
            "--out",
            str(tmp_path),
            "--dry-run",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    assert len(out) == 2 and all(line.split()[0] == "fresh" for line in out)
    assert "sweep" in rewardc.cli.SUBCOMMANDS and "report" in rewardc.cli.SUBCOMMANDS


def test_reward_params_go_only_to_rewards_that_declare_them(tmp_path):
    shaped = REPO / "rewards" / "paper" / "axes_priority_shaped.reward"
    specs = sw.plan(
        [VANILLA, shaped], out=tmp_path, env="FetchReach-v4", seeds=1, timesteps=1000, params=["gamma=0.98"]
    )
    assert [s.params for s in specs] == [(), ("gamma=0.98",)]
    assert specs[1].command(resume=False)[-2:] == ["--param", "gamma=0.98"]
    with pytest.raises(ValueError, match="ran with params"):
        sw.plan([shaped], out=tmp_path, env="FetchReach-v4", seeds=1, timesteps=1000)


def test_a_comment_edit_is_not_a_changed_reward_and_hyperparams_are_copied(tmp_path):
    hp = tmp_path / "hp.yaml"
    hp.write_text("batch_size: 64\n")
    out = tmp_path / "sweep"
    sw.plan([VANILLA], out=out, env="FetchReach-v4", seeds=1, timesteps=1000, hyperparams=hp)
    edited = tmp_path / "vanilla.reward"
    edited.write_text("# a new comment\n" + VANILLA.read_text())
    (spec,) = sw.plan([edited], out=out, env="FetchReach-v4", seeds=1, timesteps=1000, hyperparams=hp)
    assert spec.hyperparams == str(out.resolve() / "hyperparams.yaml")
    assert (out / "hyperparams.yaml").read_text() == "batch_size: 64\n"
    assert spec.command(resume=False)[-2:] == ["--hyperparams", spec.hyperparams]
    hp.write_text("batch_size: 128\n")
    with pytest.raises(ValueError, match="differs from the file this sweep started with"):
        sw.plan([VANILLA], out=out, env="FetchReach-v4", seeds=1, timesteps=1000, hyperparams=hp)
    with pytest.raises(ValueError, match="give it again"):
        sw.plan([VANILLA], out=out, env="FetchReach-v4", seeds=1, timesteps=1000)
