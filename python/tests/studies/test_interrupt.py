"""Training that survives being killed: SIGINT and SIGKILL mid-run, then `--resume`; damaged run files; sweeps.

The slow tests are real `rewardc train` processes on FetchReach-v4 with small budgets.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import PAPER, kill_processes_mentioning
from rewardc.studies import checkpoint as ckpt
from rewardc.studies import runfiles as _io
from rewardc.studies import sweep as sw
from rewardc.studies.runfiles import RunFileError

VANILLA = PAPER / "vanilla.reward"
AXES = PAPER / "axes_priority.reward"
TOTAL, EVERY = 400, 200  # timesteps, checkpoint interval
# A kill guard on each wait for a training process (its start, a checkpoint, its end), not a timing:
# on a loaded 2-core machine a run that costs seconds of CPU can take minutes.
GUARD = 900
TINY = [
    "--eval-freq",
    "100",
    "--eval-episodes",
    "2",
    "--checkpoint-freq",
    str(EVERY),
    "--hp",
    "learning_starts=100",
    "--no-progress-bar",
    "--torch-threads",
    "1",
]


def _env() -> dict[str, str]:
    import rewardc

    root = str(Path(rewardc.__file__).resolve().parents[1])
    return dict(
        os.environ,
        PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p),
        PYTHONUNBUFFERED="1",
    )


def _train_cmd(out: Path, *extra: str, reward: Path = VANILLA) -> list[str]:
    return [
        sys.executable,
        "-m",
        "rewardc",
        "train",
        str(reward),
        "--timesteps",
        str(TOTAL),
        "--out",
        str(out),
        *TINY,
        *extra,
    ]


def _wait(proc: subprocess.Popen[str], done, what: str, timeout: float = GUARD) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        assert proc.poll() is None, f"the process ended ({proc.returncode}) before {what}"
        assert time.monotonic() < deadline, f"no {what} within {timeout} s"
        time.sleep(0.05)


def _latest(out: Path) -> int | None:
    try:
        return int(json.loads((out / "checkpoints" / "latest.json").read_text())["timesteps"])
    except (OSError, ValueError, KeyError):
        return None


def _evaluated(out: Path) -> list[int]:
    path = out / "evaluations.csv"
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [int(float(r["timesteps"])) for r in csv.DictReader(f) if r.get("wall_time")]


def _logged_steps(out: Path) -> list[int]:
    with (out / "progress.csv").open(newline="") as f:
        return [int(float(r["time/total_timesteps"])) for r in csv.DictReader(f) if r.get("time/total_timesteps")]


def _buffer_size(path: Path) -> int:
    with path.open("rb") as f:
        return int(pickle.load(f).size())


def _hashes(root: Path) -> dict[str, str]:
    """The SHA-256 of every file under `root` but the lock (whose content is the last holder's pid)."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }


def _resume_and_check(out: Path, resumed_at: int, before: list[int]) -> None:
    """`--resume` goes on from the checkpoint at `resumed_at` with its replay buffer, to TOTAL, with consistent logs."""
    done = subprocess.run(
        _train_cmd(out, "--resume"), env=_env(), capture_output=True, text=True, timeout=GUARD, check=False
    )
    assert done.returncode == 0, done.stderr
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "finished" and record["timesteps_done"] == TOTAL
    assert record["resumed_from"][-1] | {"at": None} == {
        "checkpoint": f"step_{resumed_at}",
        "timesteps": resumed_at,
        "replay_buffer": resumed_at,
        "at": None,
    }
    steps = _evaluated(out)
    assert steps == sorted(set(steps)) and steps[-1] == TOTAL  # one row per evaluation: none repeated, none lost
    assert [s for s in steps if s <= resumed_at] == [s for s in before if s <= resumed_at]
    logged = _logged_steps(out)
    assert logged == sorted(logged) and logged[-1] == TOTAL  # rows logged past the checkpoint were dropped
    # The replay buffer went on from the checkpoint's: the final one holds every transition of the run.
    assert _buffer_size(out / "checkpoints" / f"step_{TOTAL}" / "replay_buffer.pkl") == TOTAL
    assert not any(p.name.startswith(".") for p in (out / "checkpoints").iterdir())  # no stale temporaries


@pytest.mark.slow
def test_sigint_checkpoints_stops_and_resumes(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(_train_cmd(out), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait(proc, lambda: _latest(out) is not None, "first checkpoint")
        reached = max(_evaluated(out))
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=GUARD)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "stopped by SIGINT" in stderr and "--resume" in stderr and "Traceback" not in stderr
    stopped = _latest(out)
    assert stopped is not None and reached <= stopped < TOTAL  # saved where it stopped: nothing lost
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "interrupted" and record["timesteps_done"] == stopped
    assert _buffer_size(out / "checkpoints" / f"step_{stopped}" / "replay_buffer.pkl") == stopped
    _resume_and_check(out, stopped, _evaluated(out))


@pytest.mark.slow
def test_sigkill_loses_at_most_one_checkpoint_interval(tmp_path, capsys):
    from rewardc.studies.train import main

    out = tmp_path / "run"
    proc = subprocess.Popen(_train_cmd(out), env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        # Past a checkpoint by at least one evaluation, so that rows after the checkpoint must be dropped.
        _wait(
            proc,
            lambda: (_latest(out) or TOTAL) + 100 <= max(_evaluated(out), default=0),
            "evaluation past a checkpoint",
        )
        # While it runs, a second process may not write the same run.
        assert main([str(VANILLA), "--timesteps", str(TOTAL), "--out", str(out), "--resume", *TINY]) == 2
        assert "/.lock` is held by process" in capsys.readouterr().err
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    before = _evaluated(out)
    reached = before[-1]  # the kill came after this step (its last evaluation) and before the next evaluation
    latest = _latest(out)
    assert latest is not None and reached - EVERY <= latest <= reached  # at most one interval lost
    ckpt.read_latest(out / "checkpoints").verify(
        ("model.zip", "replay_buffer.pkl")
    )  # the pointer names a complete checkpoint
    assert json.loads((out / "run.json").read_text())["status"] == "running"  # it had no chance to say otherwise
    _resume_and_check(out, latest, before)


# -- damaged files -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A complete short run (checkpoints at 100, 200, 300) to damage copies of."""
    from rewardc.studies.train import train

    out = tmp_path_factory.mktemp("finished") / "run"
    train(
        AXES,
        out=out,
        timesteps=300,
        eval_freq=0,
        eval_episodes=1,
        checkpoint_freq=100,
        progress_bar=False,
        overrides={"learning_starts": 50},
    )
    return out


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 16] = bytes(b ^ 0xFF for b in data[middle : middle + 16])
    path.write_bytes(bytes(data))


def _drop_manifests(run: Path) -> None:
    """A checkpoint as written before manifests: nothing to check the files against before loading them."""
    for manifest in (run / "checkpoints").glob("step_*/checkpoint.json"):
        manifest.unlink()


DAMAGES = {
    "truncated-model": ("checkpoints/step_300/model.zip", _truncate, "truncated"),
    "corrupt-model": ("checkpoints/step_300/model.zip", _flip, "SHA-256 differs"),
    "truncated-replay-buffer": ("checkpoints/step_300/replay_buffer.pkl", _truncate, "truncated"),
    "corrupt-normalization": ("checkpoints/step_300/vecnormalize.pkl", _flip, "SHA-256 differs"),
    "missing-replay-buffer": ("checkpoints/step_300/replay_buffer.pkl", Path.unlink, "is missing"),
    "truncated-run-json": ("run.json", _truncate, "truncated or corrupt"),
    "empty-run-json": ("run.json", lambda p: p.write_text(""), "is empty"),
    "corrupt-latest": ("checkpoints/latest.json", lambda p: p.write_bytes(b"\x00\xff garbage"), "corrupt"),
    "corrupt-manifest": ("checkpoints/step_300/checkpoint.json", _truncate, "truncated or corrupt"),
    # Without a manifest the loaders see the damage: their errors become the same one-line error.
    "unverified-truncated-buffer": (
        "checkpoints/step_300/replay_buffer.pkl",
        _truncate,
        "cannot be loaded as a replay buffer",
    ),
    "unverified-corrupt-model": ("checkpoints/step_300/model.zip", _truncate, "cannot be loaded as a model"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(DAMAGES))
def test_a_damaged_run_file_is_a_clear_error_and_nothing_is_overwritten(finished_run, tmp_path, case, capsys):
    from rewardc.cli import run

    name, damage, expected = DAMAGES[case]
    out = tmp_path / "run"
    shutil.copytree(finished_run, out)
    if case.startswith("unverified"):
        _drop_manifests(out)
    damage(out / name)
    before = _hashes(out)

    code = run(
        [
            "train",
            str(AXES),
            "--timesteps",
            "400",
            "--eval-freq",
            "0",
            "--checkpoint-freq",
            "100",
            "--hp",
            "learning_starts=50",
            "--out",
            str(out),
            "--resume",
            "--no-progress-bar",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert lines[0].startswith(f"error: `{out / name}` ") and expected in lines[0], err
    assert lines[1].startswith("  help: ") and len(lines) == 2, err
    assert _hashes(out) == before  # nothing rewritten: not run.json, not the logs, not the damaged file

    from rewardc.studies.train import train

    with pytest.raises(RunFileError) as caught:  # the same from Python, naming the file
        train(
            AXES,
            out=out,
            timesteps=400,
            eval_freq=0,
            checkpoint_freq=100,
            resume=True,
            progress_bar=False,
            overrides={"learning_starts": 50},
        )
    assert caught.value.path == out / name
    assert _hashes(out) == before


@pytest.mark.slow
def test_a_damaged_checkpoint_from_the_command_line_prints_no_traceback(finished_run, tmp_path):
    """Flipped bytes inside the buffer's arrays: pickle would load them without a word; the manifest does not."""
    out = tmp_path / "run"
    shutil.copytree(finished_run, out)
    _flip(out / "checkpoints" / "step_300" / "replay_buffer.pkl")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "rewardc",
            "train",
            str(AXES),
            "--timesteps",
            "400",
            "--eval-freq",
            "0",
            "--checkpoint-freq",
            "100",
            "--hp",
            "learning_starts=50",
            "--out",
            str(out),
            "--resume",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=GUARD,
        check=False,
    )
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and "replay_buffer.pkl" in done.stderr.splitlines()[0], done.stderr
    # The help points at the older checkpoint that is still complete.
    assert "step_200" in done.stderr


# -- atomic writes, without training ----------------------------------------------------------------


class _FakeModel:
    """What `checkpoint.save` uses of an SB3 model; `fail` interrupts it half-way through the replay buffer."""

    def __init__(self, steps: int, fail: str | None = None):
        self.num_timesteps, self.fail = steps, fail

    def save(self, path: Path) -> None:
        Path(path).write_bytes(b"model %d" % self.num_timesteps)

    def save_replay_buffer(self, path: Path) -> None:
        with open(path, "wb") as f:
            f.write(b"half a buffer")
            f.flush()
            if self.fail == "interrupt":
                raise KeyboardInterrupt
            if self.fail == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            f.write(b" and the rest")

    def get_vec_normalize_env(self) -> None:
        return None


def test_an_interrupted_checkpoint_leaves_the_previous_one_latest_and_intact(tmp_path):
    checkpoints = tmp_path / "checkpoints"
    ckpt.save(checkpoints, _FakeModel(100), wall_time=1.0, keep=2)
    before = _hashes(tmp_path)
    with pytest.raises(KeyboardInterrupt):
        ckpt.save(checkpoints, _FakeModel(200, fail="interrupt"), wall_time=2.0, keep=2)
    assert _hashes(tmp_path) == before  # no step_200, no temporaries
    latest = ckpt.read_latest(checkpoints)
    assert latest is not None and latest.timesteps == 100
    latest.verify(("model.zip", "replay_buffer.pkl"))


def test_a_kill_during_a_checkpoint_leaves_the_previous_one_latest_and_intact(tmp_path):
    checkpoints = tmp_path / "checkpoints"
    ckpt.save(checkpoints, _FakeModel(100), wall_time=1.0, keep=2)
    before = _hashes(tmp_path)
    script = (
        "import sys; from pathlib import Path; sys.path[:0] = [sys.argv[2], str(Path(sys.argv[2]).parent)]; "
        "from test_interrupt import _FakeModel; "
        "from rewardc.studies import checkpoint; checkpoint.save(Path(sys.argv[1]), _FakeModel(200, fail='kill'), 2.0, 2)"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(checkpoints), str(Path(__file__).parent)], env=_env(), check=False
    )
    assert done.returncode == -signal.SIGKILL
    leftovers = [p for p in checkpoints.iterdir() if p.name.startswith(".")]
    assert len(leftovers) == 1 and leftovers[0].is_dir()  # the half-written checkpoint, never renamed into place
    latest = ckpt.read_latest(checkpoints)
    assert latest is not None and latest.timesteps == 100
    latest.verify(("model.zip", "replay_buffer.pkl"))
    assert _io.remove_stale_temps(checkpoints) == leftovers
    assert _hashes(tmp_path) == before


def test_checkpoints_of_an_abandoned_timeline_are_pruned_first(tmp_path):
    checkpoints = tmp_path / "checkpoints"
    for steps in (100, 200, 300):
        ckpt.save(checkpoints, _FakeModel(steps), wall_time=steps / 100, keep=3)
    # Resumed from step_100 (say step_200 and step_300 were damaged): the next checkpoint replaces that timeline.
    (checkpoints / "latest.json").write_text(json.dumps({"dir": "step_100", "timesteps": 100}))
    ckpt.save(checkpoints, _FakeModel(150), wall_time=1.5, keep=3)
    assert sorted(p.name for p in checkpoints.glob("step_*")) == ["step_100", "step_150"]
    assert ckpt.read_latest(checkpoints).timesteps == 150


def test_atomic_write_keeps_the_old_file_when_interrupted(tmp_path):
    path = tmp_path / "run.json"
    _io.write_json(path, {"status": "running"})

    def interrupted() -> None:
        with _io.atomic_path(path) as tmp:
            tmp.write_text('{"status": "fin')
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted()
    assert json.loads(path.read_text()) == {"status": "running"} and os.listdir(tmp_path) == ["run.json"]


def test_read_json_names_the_file(tmp_path):
    for text, problem in (("", "is empty"), ('{"a": 1', "is not valid JSON"), ("[1, 2]", "holds a JSON list")):
        (tmp_path / "x.json").write_text(text)
        with pytest.raises(RunFileError, match=problem) as caught:
            _io.read_json(tmp_path / "x.json", "the record")
        assert caught.value.path == tmp_path / "x.json" and "\n" not in str(caught.value)
    with pytest.raises(RunFileError, match="is missing"):
        _io.read_json(tmp_path / "none.json", "the record")


def test_trimming_drops_rows_after_the_checkpoint_and_a_cut_row(tmp_path):
    from rewardc.studies.records import read_evaluations as _read_evaluations
    from rewardc.studies.train.run import _trim_csv

    path = tmp_path / "evaluations.csv"
    path.write_text("timesteps,success_rate,wall_time\n0,0.0,1.0\n100,0.5,2.0\n200,0.5,3.0\n300,0.")
    assert [r["timesteps"] for r in _read_evaluations(path)] == [0, 100, 200]
    _trim_csv(path, "timesteps", 100)
    assert path.read_text() == "timesteps,success_rate,wall_time\n0,0.0,1.0\n100,0.5,2.0\n"


def _sigint_to_this_thread() -> None:
    """SIGINT to the main thread, whose Python handler has run when this returns.

    `os.kill(os.getpid(), ...)` lets the kernel pick any thread of the process (torch's and the
    test runner's are there too): the handler then runs whenever that thread is next scheduled,
    which a loaded machine may put off past any sleep. `signal.pthread_kill` delivers to this
    thread and runs the pending handler before it returns.
    """
    assert threading.current_thread() is threading.main_thread()
    signal.pthread_kill(threading.get_ident(), signal.SIGINT)


def test_a_second_signal_after_the_debounce_stops_at_once():
    with ckpt.StopRequest() as stop:
        stop.DEBOUNCE = 3600.0  # a loaded machine may take long between two lines
        _sigint_to_this_thread()
        assert stop.signum == signal.SIGINT
        _sigint_to_this_thread()  # the same Ctrl-C, passed on by a sweep: ignored
        assert stop.signum == signal.SIGINT
        stop.DEBOUNCE = 0.0  # from now on, a second interrupt
        with pytest.raises(KeyboardInterrupt):
            _sigint_to_this_thread()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# -- sweeps ------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_sweep_interrupted_and_restarted_resumes_without_redoing_finished_runs(tmp_path):
    out = tmp_path / "sweep"
    first, second = out / "runs" / "vanilla" / "seed_0", out / "runs" / "axes_priority" / "seed_0"
    # Small and mostly rollout (gradient steps from step 200 on): what is tested is the sweep's bookkeeping.
    tiny = [
        "--timesteps",
        "300",
        "--eval-freq",
        "100",
        "--eval-episodes",
        "1",
        "--checkpoint-freq",
        "100",
        "--hp",
        "learning_starts=200",
    ]
    cmd = [
        sys.executable,
        "-m",
        "rewardc",
        "sweep",
        str(VANILLA),
        str(AXES),
        "--seeds",
        "1",
        "--jobs",
        "1",
        "--out",
        str(out),
        *tiny,
    ]
    proc = subprocess.Popen(
        cmd, env=_env(), start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait(
            proc,
            lambda: (first / sw.DONE).exists() and _latest(second) is not None,
            "a finished and a checkpointed run",
        )
        # Ctrl-C: the sweep's group gets it; the run, in a group of its own, gets it once, from the sweep.
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=GUARD)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        kill_processes_mentioning([str(out)])  # nothing, unless the run outlived its sweep
    assert proc.returncode == 130 and "rerun the same command to resume" in stderr, stderr
    interrupted = json.loads((second / "run.json").read_text())
    assert interrupted["status"] == "interrupted"  # it checkpointed and stopped, not killed at once
    stopped = _latest(second)
    assert sw.summarize(out)["counts"] == {"finished": 1, "interrupted": 1}
    done_mark = (first / sw.DONE).stat().st_mtime_ns

    again = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=GUARD, check=False)
    assert again.returncode == 0, again.stderr
    assert "1 already finished" in again.stdout
    assert (first / sw.DONE).stat().st_mtime_ns == done_mark
    assert (first / "train.log").read_text().count("\n# ") == 1  # the finished run was not started again
    assert "--resume" in (second / "train.log").read_text()
    record = json.loads((second / "run.json").read_text())
    assert record["status"] == "finished" and record["resumed_from"][-1]["timesteps"] == stopped
    steps = _evaluated(second)
    assert steps == sorted(set(steps)) and steps[-1] == 300
    assert json.loads((out / "summary.json").read_text())["counts"] == {"finished": 2}


@pytest.mark.slow
def test_the_runs_of_a_sweep_killed_on_its_own_checkpoint_and_stop(tmp_path):
    """SIGKILL to the sweep alone (not its process group): its run is told (SIGTERM on the parent's death)."""
    out = tmp_path / "sweep"
    run = out / "runs" / "vanilla" / "seed_0"
    cmd = [sys.executable, "-m", "rewardc", "sweep", str(VANILLA), "--seeds", "1", "--out", str(out),
           "--timesteps", str(TOTAL), *TINY[:6], "--hp", "learning_starts=100"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=_env(), start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        _wait(proc, lambda: _latest(run) is not None, "a checkpoint")
        reached = max(_evaluated(run))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + GUARD
        while json.loads((run / "run.json").read_text())["status"] == "running":
            assert time.monotonic() < deadline, f"the orphaned run did not stop within {GUARD} s"
            time.sleep(0.1)
    finally:
        with contextlib.suppress(ProcessLookupError):  # the sweep's group: empty once it is dead
            os.killpg(proc.pid, signal.SIGKILL)
        kill_processes_mentioning([str(out)])  # the run, should it still be there
    record = json.loads((run / "run.json").read_text())
    assert record["status"] == "interrupted" and reached <= record["timesteps_done"] == _latest(run) < TOTAL
    with ckpt.run_lock(run, wait=30):  # and it has let go of the run
        pass


def test_a_corrupt_sweep_json_is_an_error_and_is_kept(tmp_path, capsys):
    out = tmp_path / "sweep"
    sw.plan([VANILLA], out=out, env="FetchReach-v4", seeds=1, timesteps=400)
    _truncate(out / "sweep.json")
    before = (out / "sweep.json").read_bytes()
    code = sw.main([str(VANILLA), "--seeds", "1", "--timesteps", "400", "--out", str(out), "--dry-run"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: `{out.resolve() / 'sweep.json'}` ") and "help:" in err
    assert (out / "sweep.json").read_bytes() == before
