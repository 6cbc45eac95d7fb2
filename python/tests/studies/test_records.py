"""The study files, each through its one owner (`rewardc.studies.records`): written and read back.

Every format round-trips: what a writer is given is what the file holds (as data, in the order it was
given) and what the reader returns. The committed studies' files are the compatibility fixtures: each
one reads, and written again through its writer it holds the same data. The evaluation frame the
report reads is checked against pandas' own reading of each committed `evaluations.csv`.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from pydantic import ValidationError

from conftest import REPO
from rewardc.studies import records
from rewardc.studies.records import RunRecord, SweepRecord, SweepSummary
from rewardc.studies.runfiles import RunFileError

STUDIES = REPO / "studies"
RUN_FILES = sorted(STUDIES.glob("**/runs/*/seed_*/run.json"))
EVALUATION_FILES = sorted(STUDIES.glob("**/runs/*/seed_*/evaluations.csv"))
SWEEP_FILES = sorted(STUDIES.glob("*/sweep.json"))
SUMMARY_FILES = sorted(STUDIES.glob("*/summary.json"))


def _same(a: object, b: object) -> bool:
    """Equal as JSON data, key order included, NaN equal to NaN (as json writes and reads it)."""
    return json.dumps(a) == json.dumps(b)


def _run_data() -> dict[str, object]:
    """A run record as `rewardc train` builds one, with a NaN success rate (an env without `is_success`)."""
    return {
        "reward": {"name": "axes_priority", "path": "/r/axes_priority.reward", "params": {"w": [10.0, 5.0, 1.0]}},
        "env": "FetchReach-v4",
        "algo": "sac",
        "seed": 3,
        "timesteps": 2000,
        "her": True,
        "hyperparams": {"batch_size": 256, "policy_kwargs": "dict(net_arch=[64, 64])"},
        "hyperparam_sources": {"batch_size": "zoo"},
        "norm_reward": False,
        "evaluation": {"freq": 500, "episodes": 10, "deterministic": True},
        "checkpoint_freq": 5000,
        "versions": {"python": "3.11.7", "rewardc": "0.1.0"},
        "command": ["rewardc", "train"],
        "provenance": {
            "git": {"commit": "abc", "dirty": False, "changed": [], "root": "/src"},
            "versions": {"python": "3.11.7"},
            "command": ["python", "-m", "rewardc.studies.train"],
            "cwd": "/src",
            "machine": {"cpu": "cpu", "cpus": 2, "platform": "Linux", "hostname": "h"},
        },
        "started": "2026-01-01T00:00:00+00:00",
        "status": "finished",
        "model_kwargs": {"learning_rate": 0.001},
        "wrappers": {"train": ["DummyVecEnv(n_envs=1)", "Monitor", "RewardWrapper"], "eval": ["DummyVecEnv(n_envs=1)"]},
        "normalization": {"observations": True, "reward": False, "norm_obs": True, "clip_obs": 10.0},
        "finished": "2026-01-01T00:10:00+00:00",
        "timesteps_done": 2000,
        "wall_time": 61.5,
        "final_evaluation": {"timesteps": 2000, "success_rate": math.nan, "mean_reward": -3.5},
        "a_key_of_a_later_version": [1, 2],
    }


def test_run_json_round_trips(tmp_path: Path) -> None:
    data = _run_data()
    path = tmp_path / "run.json"
    written = records.write_run(path, data)
    assert _same(json.loads(path.read_text()), data)
    assert list(json.loads(path.read_text())) == list(data)
    read = records.read_run(path)
    # (Compared as data: the NaN success rate is not equal to itself.)
    assert _same(read.model_dump(), written.model_dump())
    assert _same(records.read_record(path, RunRecord).model_dump(), written.model_dump())
    assert read.seed == 3 and read.reward.name == "axes_priority" and read.commit == "abc" and read.dirty is False
    assert read.normalization is not None and read.normalization.observations and read.reward_normalized is False
    assert read.wrappers["train"][-1] == "RewardWrapper" and read.final_evaluation is not None
    assert math.isnan(read.final_evaluation["success_rate"])
    # Written again from what was read, the file holds the same data (a model writes its keys in its order).
    again = tmp_path / "again.json"
    records.write_run(again, read)
    assert json.dumps(json.loads(again.read_text()), sort_keys=True) == json.dumps(data, sort_keys=True)


def test_a_run_record_of_the_wrong_type_is_refused_before_it_is_written(tmp_path: Path) -> None:
    path = tmp_path / "run.json"
    with pytest.raises(ValidationError, match="seed"):
        records.write_run(path, {**_run_data(), "seed": "three"})
    assert not path.exists()


def test_a_damaged_run_json_is_a_run_file_error_for_resuming_and_a_record_error_for_reports(tmp_path: Path) -> None:
    path = tmp_path / "run.json"
    path.write_text('{"seed": [1]}')
    with pytest.raises(RunFileError, match="is not a RunRecord"):
        records.read_run(path)
    with pytest.raises(records.RecordError, match="is not a RunRecord"):
        records.read_record(path, RunRecord)


@pytest.mark.parametrize("path", RUN_FILES, ids=lambda p: str(p.relative_to(STUDIES)))
def test_every_committed_run_json_reads_and_writes_back_the_same(path: Path, tmp_path: Path) -> None:
    committed = json.loads(path.read_text())
    record = records.read_run(path)
    assert record.env == committed.get("env") and record.seed == committed.get("seed")
    records.write_run(tmp_path / "run.json", committed)
    assert _same(json.loads((tmp_path / "run.json").read_text()), committed)


def test_evaluations_csv_round_trips(tmp_path: Path) -> None:
    rows = [
        {"timesteps": 0, "success_rate": 0.0, "mean_reward": -50.0, "std_reward": 0.0, "mean_ep_length": 50.0},
        {"timesteps": 500, "success_rate": math.nan, "mean_reward": -12.25, "std_reward": 1.5, "mean_ep_length": 50.0},
    ]
    rows = [{**r, "wall_time": 1.0 + i} for i, r in enumerate(rows)]
    path = tmp_path / "evaluations.csv"
    records.write_evaluations(path, [{**r, "not_a_column": 1} for r in rows])
    with path.open(newline="") as f:
        assert next(csv.reader(f)) == list(records.EVALUATION_COLUMNS)
    read = records.read_evaluations(path)
    assert _same(read, rows) and isinstance(read[1]["timesteps"], int)
    frame = records.evaluations_frame(path)
    # The report reads the rows that have a success rate.
    assert frame["timesteps"].tolist() == [0] and frame["mean_reward"].tolist() == [-50.0]
    assert records.read_evaluations(tmp_path / "none.csv") == []


def test_an_evaluations_csv_without_its_columns_is_a_record_error(tmp_path: Path) -> None:
    path = tmp_path / "evaluations.csv"
    path.write_text("step,success\n0,0.0\n")
    with pytest.raises(records.RecordError, match="no column success_rate, timesteps"):
        records.read_evaluations(path)


@pytest.mark.parametrize("path", EVALUATION_FILES, ids=lambda p: str(p.relative_to(STUDIES)))
def test_every_committed_evaluations_csv_reads_as_pandas_reads_it(path: Path) -> None:
    pd = pytest.importorskip("pandas")
    expected = pd.read_csv(path).apply(pd.to_numeric, errors="coerce").dropna(subset=["timesteps", "success_rate"])
    expected = expected.sort_values("timesteps", kind="stable").reset_index(drop=True)
    frame = records.evaluations_frame(path)
    assert list(frame.columns) == list(expected.columns)
    assert frame["timesteps"].tolist() == expected["timesteps"].tolist()
    for column in expected.columns:
        assert _same(frame[column].tolist(), expected[column].tolist()), column


def _sweep_data() -> dict[str, object]:
    return {
        "format": 1,
        "env": "FetchReach-v4",
        "algo": "ddpg",
        "timesteps": 4000,
        "seeds": [0, 1],
        "eval_freq": 200,
        "eval_episodes": 25,
        "checkpoint_freq": 1000,
        "hyperparams": None,
        "hp": ["gamma=0.98"],
        "norm_reward": False,
        "rewards": {
            "vanilla": {
                "source": "/r/vanilla.reward",
                "file": "/s/rewards/vanilla.reward",
                "sha256": "0f",
                "params": [],
            }
        },
        "order": ["vanilla"],
        "created": "2026-01-01T00:00:00+00:00",
        "study": {"file": "/s/study.toml", "sha256": "aa", "name": "s"},
    }


def test_sweep_json_round_trips(tmp_path: Path) -> None:
    data = _sweep_data()
    path = tmp_path / "sweep.json"
    written = records.write_sweep(path, data)
    assert _same(json.loads(path.read_text()), data)
    assert records.read_sweep(path) == written == records.read_record(path, SweepRecord)
    assert written.rewards["vanilla"].file == "/s/rewards/vanilla.reward" and written.hp == ["gamma=0.98"]


@pytest.mark.parametrize("path", SWEEP_FILES, ids=lambda p: str(p.relative_to(STUDIES)))
def test_every_committed_sweep_json_reads_and_writes_back_the_same(path: Path, tmp_path: Path) -> None:
    committed = json.loads(path.read_text())
    assert records.read_sweep(path).order == committed.get("order", [])
    records.write_sweep(tmp_path / "sweep.json", committed)
    assert _same(json.loads((tmp_path / "sweep.json").read_text()), committed)


def test_summary_round_trips(tmp_path: Path) -> None:
    row = {
        "reward": "vanilla",
        "seed": 0,
        "status": "failed",
        "timesteps": 4000,
        "timesteps_done": 1000,
        "final_success": 0.25,
        "best_success": 0.5,
        "wall_time": 20.0,
        "steps_per_second": 50.0,
        "dir": "/s/runs/vanilla/seed_0",
        "exit_code": 1,
        "log": "/s/runs/vanilla/seed_0/train.log",
    }
    data = {
        "sweep": {"env": "FetchReach-v4"},
        "rewards": ["vanilla"],
        "counts": {"failed": 1},
        "updated": "t",
        "runs": [row],
    }
    written = records.write_summary(tmp_path, data)
    assert _same(json.loads((tmp_path / "summary.json").read_text()), data)
    assert records.read_record(tmp_path / "summary.json", SweepSummary) == written
    with (tmp_path / "summary.csv").open(newline="") as f:
        table = list(csv.reader(f))
    assert table[0] == list(records.SUMMARY_COLUMNS)
    assert table[1] == [str(row[c]) for c in records.SUMMARY_COLUMNS]


@pytest.mark.parametrize("path", SUMMARY_FILES, ids=lambda p: str(p.relative_to(STUDIES)))
def test_every_committed_summary_reads_and_writes_back_the_same(path: Path, tmp_path: Path) -> None:
    committed = json.loads(path.read_text())
    assert len(records.read_record(path, SweepSummary).runs) == len(committed["runs"])
    records.write_summary(tmp_path, committed)
    assert _same(json.loads((tmp_path / "summary.json").read_text()), committed)
    committed_csv = path.with_name("summary.csv")
    if committed_csv.exists():
        assert (tmp_path / "summary.csv").read_text() == committed_csv.read_text()
