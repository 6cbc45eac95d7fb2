"""Checkpoints of a `rewardc train` run: written atomically, verified when read, and saved on interrupt.

A checkpoint is a directory `checkpoints/step_N/` holding `model.zip`,
`replay_buffer.pkl`, `vecnormalize.pkl` (when the run normalizes) and
`checkpoint.json`, the manifest: timesteps, wall time, and the size and
SHA-256 of every file. It is filled in a hidden temporary directory, every
file is synced to disk, and only then is the directory renamed into place and
`checkpoints/latest.json` (the pointer to the newest checkpoint) replaced, so
a kill at any moment leaves the previous checkpoint the latest and intact.

Reading a checkpoint checks every file against the manifest before SB3 or
pickle see it, and turns any failure to load into a :class:`RunFileError`
naming the file. A checkpoint is taken at a rollout boundary: after the last
step's transition is in the replay buffer and its gradient steps are done.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any, Self, TypeVar

from . import runfiles
from .runfiles import RunFileError

__all__ = [
    "LATEST",
    "MANIFEST",
    "Checkpoint",
    "RunFileError",
    "StopRequest",
    "StopTraining",
    "TrainingInterrupted",
    "load",
    "read_latest",
    "run_lock",
    "save",
]

LATEST = "latest.json"
MANIFEST = "checkpoint.json"
MODEL, REPLAY_BUFFER, VEC_NORMALIZE = "model.zip", "replay_buffer.pkl", "vecnormalize.pkl"
FORMAT = 1

T = TypeVar("T")


@dataclass(frozen=True)
class Checkpoint:
    """One checkpoint directory, as its manifest describes it."""

    dir: Path
    timesteps: int
    wall_time: float
    #: file name -> {"bytes": size, "sha256": digest}; empty for a checkpoint written before manifests
    files: dict[str, dict[str, Any]] = field(default_factory=dict)

    def path(self, name: str) -> Path:
        return self.dir / name

    def verify(self, needed: tuple[str, ...]) -> None:
        """Checks that the `needed` files exist and every file matches the manifest; raises `RunFileError`."""
        for name in sorted(set(needed) | set(self.files)):
            path = self.path(name)
            if not path.is_file():
                raise RunFileError(path, "is missing from the checkpoint", _older_help(self.dir))
            expected = self.files.get(name)
            if expected is None:
                continue
            size = path.stat().st_size
            if size != expected.get("bytes"):
                raise RunFileError(
                    path,
                    f"is truncated or corrupt: {size} bytes, the checkpoint recorded {expected.get('bytes')}",
                    _older_help(self.dir),
                )
            if runfiles.file_digest(path) != expected.get("sha256"):
                raise RunFileError(
                    path, "is corrupt: its SHA-256 differs from the one the checkpoint recorded", _older_help(self.dir)
                )


def _complete(where: Path) -> bool:
    return (where / MANIFEST).is_file() or ((where / MODEL).is_file() and (where / REPLAY_BUFFER).is_file())


def _older_help(damaged: Path) -> str:
    older = sorted(
        (p for p in damaged.parent.glob("step_*") if p.is_dir() and p != damaged and _complete(p)), key=_step_of
    )
    if older:
        return (
            f"the checkpoint `{damaged.name}` is damaged; to resume from `{older[-1].name}` instead, set "
            f'`"dir": "{older[-1].name}"` in `{damaged.parent / LATEST}`, or start over in another directory'
        )
    return f"the checkpoint `{damaged.name}` is damaged and no other is complete; start over in another directory"


def _step_of(path: Path) -> int:
    try:
        return int(path.name.split("_", 1)[1])
    except (IndexError, ValueError):
        return -1


def read_latest(checkpoints: Path) -> Checkpoint | None:
    """The checkpoint `checkpoints/latest.json` names (None when there is none yet).

    A damaged pointer or manifest is a `RunFileError`; the files themselves are checked by `Checkpoint.verify`.
    """
    pointer = checkpoints / LATEST
    if not pointer.exists():
        return None
    try:
        latest = runfiles.read_json(pointer, "the pointer to the newest checkpoint")
    except RunFileError as e:
        found = sorted((p for p in checkpoints.glob("step_*") if p.is_dir() and _complete(p)), key=_step_of)
        if found:
            newest = found[-1].name
            pointer_text = json.dumps({"dir": newest, "timesteps": _step_of(found[-1])})
            e.help = (
                f"the pointer to the newest checkpoint is damaged; `{newest}` is there: write `{pointer_text}` to it"
            )
        raise
    name = latest.get("dir")
    if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
        raise RunFileError(pointer, f"names no checkpoint directory (`dir` is {name!r}): it is corrupt")
    where = checkpoints / name
    if not where.is_dir():
        raise RunFileError(where, f"is missing: `{pointer}` names it as the newest checkpoint", _older_help(where))
    manifest_path = where / MANIFEST
    # A checkpoint from before manifests: the pointer has its timesteps and wall time.
    manifest = runfiles.read_json(manifest_path, "the checkpoint's manifest") if manifest_path.exists() else latest
    try:
        timesteps = int(manifest["timesteps"])
        wall_time = float(manifest.get("wall_time", 0.0))
        files = dict(manifest.get("files", {}))
    except (KeyError, TypeError, ValueError):
        bad = manifest_path if manifest_path.exists() else pointer
        raise RunFileError(bad, "lacks the checkpoint's `timesteps` (or has malformed fields): it is corrupt") from None
    return Checkpoint(dir=where, timesteps=timesteps, wall_time=wall_time, files=files)


def save(checkpoints: Path, model: Any, wall_time: float, keep: int) -> Checkpoint:
    """Saves a checkpoint of `model`, points `latest.json` at it, and keeps the newest `keep` checkpoints."""
    steps = int(model.num_timesteps)
    checkpoints.mkdir(parents=True, exist_ok=True)
    name = f"step_{steps}"
    target = checkpoints / name
    try:
        latest = read_latest(checkpoints)
    except RunFileError:
        latest = None  # replaced below
    if latest is not None and latest.dir == target:
        return latest  # nothing has happened since
    if target.exists():
        # A checkpoint of a timeline a resume abandoned (the run resumed from an older one).
        shutil.rmtree(target)
    with runfiles.atomic_dir(target) as tmp:
        model.save(tmp / MODEL)
        model.save_replay_buffer(tmp / REPLAY_BUFFER)
        vec_normalize = model.get_vec_normalize_env()
        if vec_normalize is not None:
            vec_normalize.save(str(tmp / VEC_NORMALIZE))
        files = {
            p.name: {"bytes": p.stat().st_size, "sha256": runfiles.file_digest(p)}
            for p in sorted(tmp.iterdir())
            if p.is_file()
        }
        manifest = {"format": FORMAT, "timesteps": steps, "wall_time": wall_time, "files": files}
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    # The pointer moves only now that every file of the checkpoint is complete and on disk.
    runfiles.write_json(checkpoints / LATEST, {"dir": name, "timesteps": steps, "wall_time": wall_time})
    _prune(checkpoints, keep=max(1, keep), newest=name)
    return Checkpoint(dir=target, timesteps=steps, wall_time=wall_time, files=files)


def _prune(checkpoints: Path, keep: int, newest: str) -> None:
    """Keeps `newest` and the `keep - 1` checkpoints before it; later ones are of a timeline a resume abandoned."""
    step = _step_of(checkpoints / newest)
    others = sorted((p for p in checkpoints.glob("step_*") if p.is_dir() and p.name != newest), key=_step_of)
    older = [p for p in others if _step_of(p) < step]
    for p in [p for p in others if _step_of(p) > step] + older[: max(0, len(older) - (keep - 1))]:
        shutil.rmtree(p, ignore_errors=True)


def _guarded(path: Path, what: str, load_it: Callable[[Path], T]) -> T:
    """`load_it(path)`, with any failure of SB3, torch or pickle turned into a `RunFileError` naming `path`."""
    try:
        return load_it(path)
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as e:
        detail = (str(e).strip().splitlines() or [""])[0][:200]
        raise RunFileError(
            path,
            f"cannot be loaded as {what} ({type(e).__name__}{': ' + detail if detail else ''})",
            _older_help(path.parent),
        ) from e


def load(ckpt: Checkpoint, algo_class: Any, venv: Any, *, device: str, normalize: bool) -> tuple[Any, Any]:
    """The model (with its replay buffer) and the training env (with its normalization) of a checkpoint.

    Every file is verified first; nothing is written.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    ckpt.verify((MODEL, REPLAY_BUFFER) + ((VEC_NORMALIZE,) if normalize else ()))
    if normalize:
        venv = _guarded(ckpt.path(VEC_NORMALIZE), "normalization statistics", lambda p: VecNormalize.load(str(p), venv))
    model = _guarded(ckpt.path(MODEL), "a model", lambda p: algo_class.load(p, env=venv, device=device))

    def load_buffer(path: Path) -> None:
        with warnings.catch_warnings():
            # The checkpoint was taken mid-episode: SB3 closes that episode, as it should.
            warnings.filterwarnings("ignore", message="The last trajectory in the replay buffer will be truncated")
            model.load_replay_buffer(path)

    _guarded(ckpt.path(REPLAY_BUFFER), "a replay buffer", load_buffer)
    return model, venv


def replay_buffer_size(model: Any) -> int:
    """The transitions in a model's replay buffer."""
    buffer = getattr(model, "replay_buffer", None)
    return int(buffer.size()) if buffer is not None else 0


# -- interruption ----------------------------------------------------------------------------------


class StopTraining(Exception):
    """Raised from a callback to end `model.learn` after an interrupt's checkpoint is saved."""


class TrainingInterrupted(KeyboardInterrupt):
    """Training stopped on SIGINT or SIGTERM after saving a checkpoint; `--resume` continues it."""

    def __init__(self, signum: int, timesteps: int, checkpoint: Path | None) -> None:
        self.signum, self.timesteps, self.checkpoint = signum, timesteps, checkpoint
        name = signal.Signals(signum).name
        saved = f"checkpoint `{checkpoint}` saved" if checkpoint is not None else "no checkpoint saved"
        super().__init__(f"training stopped by {name} at {timesteps} timesteps; {saved}")


class StopRequest:
    """While active (in the main thread), SIGINT and SIGTERM ask training to stop instead of killing it.

    The first signal sets :attr:`signum`; the training loop then checkpoints at the
    next rollout boundary and stops. A second signal raises `KeyboardInterrupt` at
    once (the last complete checkpoint stays intact: every write is atomic). One
    within `DEBOUNCE` seconds of the first counts as the same interrupt: Ctrl-C in a
    terminal reaches every process of its foreground group, and a wrapper may pass it
    on as well (a sweep's own runs are in process groups of their own, and get it once).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)
    DEBOUNCE = 1.0

    def __init__(self) -> None:
        self.signum: int | None = None
        self._first = 0.0
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> Self:
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:
            if time.monotonic() - self._first < self.DEBOUNCE:
                return
            raise KeyboardInterrupt
        self.signum, self._first = signum, time.monotonic()
        # os.write, not print: a signal handler may run in the middle of another write to stderr.
        name = signal.Signals(signum).name
        message = f"rewardc train: {name}: saving a checkpoint at the next step, then stopping (again to stop at once)"
        os.write(2, (message + "\n").encode())


#: Set by `rewardc sweep` for its runs: the pid of the process that started the run.
PARENT_PID = "REWARDC_PARENT_PID"


def stop_with_parent() -> None:
    """Asks for SIGTERM when the process that started this one dies (Linux; when `PARENT_PID` is set).

    A sweep killed on its own (SIGKILL, a lost Ray worker) would otherwise leave its runs
    training as orphans; with this they checkpoint and stop (`StopRequest`), and the next
    sweep resumes them.
    """
    parent = os.environ.get(PARENT_PID)
    if not parent or not sys.platform.startswith("linux"):
        return
    import ctypes

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM, 0, 0, 0)
    if str(os.getppid()) != parent:  # it died before the request
        os.kill(os.getpid(), signal.SIGTERM)


@contextmanager
def run_lock(out: Path, wait: float = 0.0) -> Iterator[None]:
    """Holds `out/.lock` for the block: a second process training into the same directory gets a `RunFileError`.

    The lock is the kernel's (`flock`): it goes away with the process, however it dies
    (a killed process holds it until the kernel has torn it down: `wait` seconds are
    allowed for that).
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    path = out / ".lock"
    f = open(path, "a+")  # noqa: SIM115 - held open for the block
    try:
        deadline = time.monotonic() + wait
        while True:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    f.seek(0)
                    holder = f.read().strip() or "another process"
                    raise RunFileError(
                        path,
                        f"is held by process {holder}: another `rewardc train` is writing this run",
                        "wait for it to end or stop it; two processes writing one run would corrupt it",
                    ) from None
                time.sleep(0.1)
        f.truncate(0)
        f.write(f"{os.getpid()}\n")
        f.flush()
        yield
    finally:
        f.close()


def print_error(error: RunFileError) -> None:
    """The CLI's rendering: `error: ...` and, when there is one, `help: ...`."""
    print(f"error: {error}", file=sys.stderr)
    if error.help:
        print(f"  help: {error.help}", file=sys.stderr)
