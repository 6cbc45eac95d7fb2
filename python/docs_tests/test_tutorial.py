"""Every command of docs/tutorial.md, run in order, as read from the page.

The page's blocks are the script: a ```reward block with a `title` is a
file written into the working directory, a ```sh block is commands run one
after another, a ```text block titled "output" is the exact output of the
command before it. Three commands are run the way a test can:

- `pip install ".[train]"` is resolved, not installed: `--dry-run --no-index
  --no-build-isolation` against the environment `make venv` installed from
  the same pyproject.toml (building the extension a second time would take
  minutes and replace the installed package);
- `rewardc train` gets a shorter budget (`--timesteps` TIMESTEPS, `--eval-episodes`
  EVAL_EPISODES);
- `tensorboard` is started on a free port, asked for the per-term curves
  over its HTTP API, and stopped.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs/tutorial.md"
BIN = Path(sys.executable).parent
TIMESTEPS = 1000
EVAL_EPISODES = 2
#: A fenced block: its language, its attributes and its text.
BLOCK = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```\s*$", re.M | re.S)


def blocks() -> list[tuple[str, str | None, str]]:
    """(language, title, text) of the page's fenced blocks, in order."""
    out = []
    for lang, attrs, text in BLOCK.findall(PAGE.read_text()):
        title = re.search(r'title="([^"]*)"', attrs)
        out.append((lang, title.group(1) if title else None, text))
    return out


def commands(text: str) -> list[list[str]]:
    return [shlex.split(line) for line in text.replace("\\\n", " ").splitlines() if line.strip()]


def test_the_page_is_a_script_of_the_expected_shape() -> None:
    # The test below runs what the page says; this says the page still says it.
    kinds = [(lang, title) for lang, title, _ in blocks()]
    assert ("reward", "reach.reward") in kinds and ("text", "output") in kinds
    run = [c[:2] for lang, _, text in blocks() if lang == "sh" for c in commands(text)]
    assert run == [
        ["pip", "install"],
        ["rewardc", "check"],
        ["rewardc", "train"],
        ["cat", "runs/reach/evaluations.csv"],
        ["tensorboard", "--logdir"],
    ]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def tensorboard_scalars(cmd: list[str], cwd: Path, env: dict[str, str]) -> dict[str, list[float]]:
    """The scalar curves a `tensorboard` command serves, by tag."""
    port = free_port()
    proc = subprocess.Popen(
        [*cmd, "--host", "127.0.0.1", "--port", str(port)],
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    base = f"http://127.0.0.1:{port}/data/plugin/scalars"
    try:
        deadline = time.monotonic() + 120
        while True:
            assert proc.poll() is None, proc.communicate()[1]
            try:
                with urllib.request.urlopen(f"{base}/tags", timeout=5) as r:
                    tags = json.load(r)
                if tags:
                    break
            except OSError:
                pass
            assert time.monotonic() < deadline, "tensorboard did not serve the run"
            time.sleep(0.5)
        out = {}
        for run, run_tags in tags.items():
            for tag in run_tags:
                url = f"{base}/scalars?run={urllib.request.quote(run)}&tag={urllib.request.quote(tag)}"
                with urllib.request.urlopen(url, timeout=30) as r:
                    out[tag] = [float(value) for _, _, value in json.load(r)]
        return out
    finally:
        proc.terminate()
        proc.wait(timeout=30)


@pytest.mark.slow
def test_every_command_of_the_tutorial(tmp_path: Path) -> None:
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}"}
    last_output: str | None = None
    ran = []
    for lang, title, text in blocks():
        if lang == "reward" and title:
            (tmp_path / title).write_text(text)
        elif lang == "text" and title == "output":
            assert last_output is not None, "an output block before any command"
            assert last_output.strip() == text.strip(), f"the page shows:\n{text}\nthe command printed:\n{last_output}"
        elif lang == "sh":
            for cmd in commands(text):
                ran.append(cmd[0])
                if cmd[:2] == ["pip", "install"]:
                    spec = [a.replace(".[", f"{ROOT}[", 1) if a.startswith(".[") else a for a in cmd[2:]]
                    cmd = [str(BIN / "pip"), "install", "--dry-run", "--no-index", "--no-build-isolation", *spec]
                    out = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, check=False)
                    assert out.returncode == 0, out.stderr
                    assert "Would install rewardc" in out.stdout, out.stdout
                elif cmd[0] == "tensorboard":
                    curves = tensorboard_scalars(cmd, tmp_path, env)
                    for tag in ("rewardc/term/sparse", "rewardc/term/closer", "eval/success_rate"):
                        assert curves.get(tag), f"no {tag} curve: {sorted(curves)}"
                    # Each term's mean per step: -1 or 0 for `sparse`, -weight * d for `closer`.
                    assert all(-1 <= v <= 0 for v in curves["rewardc/term/sparse"])
                    assert all(v <= 0 for v in curves["rewardc/term/closer"])
                else:
                    if cmd[:2] == ["rewardc", "train"]:
                        cmd[cmd.index("--timesteps") + 1] = str(TIMESTEPS)
                        cmd += ["--eval-episodes", str(EVAL_EPISODES)]
                    out = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, check=False)
                    assert out.returncode == 0, f"{shlex.join(cmd)}:\n{out.stdout}\n{out.stderr}"
                    last_output = out.stdout
                    if cmd[0] == "cat":
                        rows = out.stdout.strip().splitlines()
                        assert rows[0].startswith("timesteps,success_rate"), rows[0]
                        assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(0, TIMESTEPS + 1, 500))
    assert ran == ["pip", "rewardc", "rewardc", "cat", "tensorboard"]
    assert (tmp_path / "runs/reach/model.zip").is_file()
