"""The Ray backend of `rewardc sweep`, for real: a local Ray instance runs one tiny training run as a task.

Needs Ray (`pip install -r python/requirements-ray.txt -c python/requirements.txt`);
skipped, with that hint, without it. About a minute on 2 cores, most of it
Ray's start-up and the training process's imports.
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ray = pytest.importorskip(
    "ray", reason="Ray is not installed: pip install -r python/requirements-ray.txt -c python/requirements.txt"
)

from rewardc.studies import sweep as sw  # noqa: E402

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture
def patient_ray_startup(monkeypatch: pytest.MonkeyPatch) -> None:
    """Gives a new Ray node minutes, not 30 s, to register with its GCS.

    `ray.init` polls `services.get_node` until the node is registered and gives up after a fixed
    30 s (`raylet_start_wait_time_s` in ray/_private/node.py, not configurable), which a loaded
    2-core machine exceeds. Here each poll waits (a kill guard, not a timing) until it succeeds.
    """
    from ray._private import services

    get_node = services.get_node

    def patient_get_node(*args: object, **kwargs: object) -> object:
        deadline = time.monotonic() + 600
        while True:
            try:
                return get_node(*args, **kwargs)
            except RuntimeError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)

    monkeypatch.setattr(services, "get_node", patient_get_node)


def test_ray_backend_runs_the_sweep_on_a_local_ray_instance(tmp_path, patient_ray_startup):
    out = tmp_path / "sweep"
    kwargs = dict(
        out=out,
        env="FetchReach-v4",
        seeds=1,
        timesteps=300,
        eval_freq=150,
        eval_episodes=2,
        checkpoint_freq=300,
        hp=["learning_starts=100", "buffer_size=1000"],
        verbose=False,
    )
    summary = sw.sweep([REPO / "rewards" / "paper" / "axes_priority.reward"], backend="ray", jobs=1, **kwargs)
    assert not ray.is_initialized(), "the sweep shuts down the Ray instance it started"
    (row,) = summary["runs"]
    assert row["status"] == "finished", row
    assert row["reward"] == "axes_priority" and row["timesteps_done"] == 300
    run = out / "runs" / "axes_priority" / "seed_0"
    with (run / "evaluations.csv").open() as f:
        assert [int(float(r["timesteps"])) for r in csv.DictReader(f)] == [0, 150, 300]
    record = json.loads((run / "run.json").read_text())
    assert record["status"] == "finished" and record["env"] == "FetchReach-v4"
    assert json.loads((out / "summary.json").read_text())["counts"] == {"finished": 1}

    # The same sweep again on Ray: the finished run is skipped without starting a task.
    again = sw.sweep([REPO / "rewards" / "paper" / "axes_priority.reward"], backend="ray", jobs=1, **kwargs)
    assert again["runs"][0]["status"] == "finished"
