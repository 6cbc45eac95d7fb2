"""The cluster path end to end on a local Ray instance: a study file, `rewardc sweep --study ... --backend ray`,
the driver killed mid-sweep, the same command again finishing the study, and `rewardc report` on the result.

Two rewards x two seeds of a few hundred steps: a couple of minutes on 2 cores, most of it start-up
(Ray's, and each training process's imports).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from conftest import kill_processes_mentioning

pytest.importorskip(
    "ray", reason="Ray is not installed: pip install -r python/requirements-ray.txt -c python/requirements.txt"
)

REPO = Path(__file__).resolve().parents[3]
PYTHON_DIR = REPO / "python"
# Guards against a hang, not limits on speed: a loaded machine took over 300 s to finish the first
# 300-step run (Ray's start-up and each training process's imports, at a load of 8 on 2 cores).
GUARD = 1800

STUDY = """
name = "ray-e2e"
env = "FetchReach-v4"
algo = "sac"
rewards = ["{paper}/vanilla.reward", "{paper}/axes_priority.reward"]
seeds = [0, 1]
timesteps = 300
checkpoint_freq = 150

[evaluation]
freq = 150
episodes = 2
hold = 1

[hyperparameters]
learning_starts = 100
buffer_size = 1000
"""


@pytest.mark.slow
def test_study_on_a_local_ray_instance_survives_a_killed_driver():
    # Ray's socket paths must stay short: a directory directly under /tmp, not pytest's tmp_path.
    root = Path(tempfile.mkdtemp(prefix="rwray", dir="/tmp"))
    ray_tmp = root / "r"
    ray_tmp.mkdir()
    study_dir = root / "study"
    study_dir.mkdir()
    (study_dir / "study.toml").write_text(STUDY.format(paper=REPO / "rewards" / "paper"))
    env = dict(os.environ, RAY_TMPDIR=str(ray_tmp), PYTHONPATH=str(PYTHON_DIR), RAY_USAGE_STATS_ENABLED="0")
    cmd = [
        sys.executable,
        "-m",
        "rewardc.studies.sweep",
        "--study",
        str(study_dir / "study.toml"),
        "--backend",
        "ray",
        "--jobs",
        "1",
    ]
    runs = study_dir / "runs"
    try:
        driver = subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True
        )
        deadline = time.monotonic() + GUARD
        while not list(runs.glob("*/seed_*/DONE")):
            assert driver.poll() is None, driver.stdout.read().decode() if driver.stdout else ""
            assert time.monotonic() < deadline, f"no run finished within {GUARD} s"
            time.sleep(0.5)
        # Kill the driver (and its process group) without warning, as a lost head node or a killed shell would.
        os.killpg(driver.pid, signal.SIGKILL)
        driver.wait()
        done_before = {p.parent for p in runs.glob("*/seed_*/DONE")}
        assert 1 <= len(done_before) < 4
        kill_processes_mentioning([str(ray_tmp), str(study_dir)])  # what the killed driver's Ray instance leaves behind

        again = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=GUARD)
        assert again.returncode == 0, again.stdout + again.stderr
        assert f"{len(done_before)} already finished" in again.stdout
        summary = json.loads((study_dir / "summary.json").read_text())
        assert summary["counts"] == {"finished": 4}, summary["counts"]
        for run in sorted(runs.glob("*/seed_*")):
            record = json.loads((run / "run.json").read_text())
            assert record["status"] == "finished" and record["timesteps_done"] == 300, run
            assert record["normalization"]["reward"] is False
            assert record["provenance"]["git"]["commit"]
        meta = json.loads((study_dir / "sweep.json").read_text())
        assert meta["study"]["name"] == "ray-e2e" and meta["seeds"] == [0, 1]

        report = subprocess.run(
            [
                sys.executable,
                "-m",
                "rewardc.studies.report",
                str(study_dir),
                "--no-trajectories",
                "--resamples",
                "500",
                "-q",
                "--allow-mixed",
            ],  # the working tree may be between commits while the test runs
            env=env,
            capture_output=True,
            text=True,
            timeout=GUARD,
        )
        assert report.returncode == 0, report.stderr
        text = (study_dir / "report" / "report.md").read_text()
        assert "| vanilla | " in text and "| axes_priority | " in text
    finally:
        kill_processes_mentioning([str(ray_tmp), str(study_dir)])
        shutil.rmtree(root, ignore_errors=True)
