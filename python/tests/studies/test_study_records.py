"""Reward studies' defaults and records: no reward normalization by default, provenance, study files, DDPG's random actions."""

from __future__ import annotations

import json
import subprocess
import warnings

import numpy as np
import pytest

from conftest import PAPER, REPO, register_fetch
from rewardc.studies import sweep as sw
from rewardc.studies.study import Study, StudyError
from rewardc.studies.train import train
from rewardc.studies.train.provenance import git_state as _git_state

register_fetch()

VANILLA = PAPER / "vanilla.reward"
TINY = {"learning_starts": 100, "buffer_size": 1000}


def _tiny_run(out, **kwargs):
    return train(
        VANILLA,
        out=out,
        timesteps=200,
        seed=0,
        eval_freq=0,
        eval_episodes=1,
        checkpoint_freq=0,
        overrides=TINY,
        progress_bar=False,
        **kwargs,
    )


def test_default_training_reward_is_not_normalized(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    _tiny_run(tmp_path / "run")
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    # The zoo's `normalize: true` normalizes the observations only.
    assert record["normalization"]["observations"] is True
    assert record["normalization"]["reward"] is False
    assert record["norm_reward"] is False
    assert record["wrappers"]["train"][0].startswith("VecNormalize(norm_obs=True, norm_reward=False")
    assert "Monitor" in record["wrappers"]["train"]
    # What the learner (and the HER buffer, through `_normalize_reward`) sees: the reward unchanged.
    venv = VecNormalize.load(str(tmp_path / "run" / "vecnormalize.pkl"), DummyVecEnv([lambda: _env()]))
    rewards = np.array([-1.0, 0.0, -1.0])
    assert not venv.norm_reward
    assert np.array_equal(venv.normalize_reward(rewards), rewards)


def _env():
    import gymnasium as gym

    import rewardc

    return rewardc.wrap(gym.make("FetchReach-v4"), rewardc.load(VANILLA))


def test_norm_reward_is_opt_in_and_warns(tmp_path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _tiny_run(tmp_path / "run", norm_reward=True)
    assert any("rescales the reward being studied" in str(w.message) for w in caught)
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["normalization"]["reward"] is True and record["norm_reward"] is True


def test_run_json_records_provenance(tmp_path):
    _tiny_run(tmp_path / "run")
    prov = json.loads((tmp_path / "run" / "run.json").read_text())["provenance"]
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    assert prov["git"]["commit"] == head and isinstance(prov["git"]["dirty"], bool)
    for dist in ("rewardc", "gymnasium", "gymnasium-robotics", "mujoco", "stable-baselines3", "torch"):
        assert prov["versions"][dist], dist
    assert prov["command"] and prov["machine"]["cpu"]


def _git(repo, *args):
    subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True)


def test_a_dirty_tree_is_recorded_as_dirty(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    (repo / "code.py").write_text("x = 1\n")
    _git(repo, "add", "code.py")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@example.com", "commit", "-q", "-m", "c")
    clean = _git_state(repo)
    assert clean["dirty"] is False and len(clean["commit"]) == 40
    (repo / "output.csv").write_text("untracked output does not count\n")
    assert _git_state(repo)["dirty"] is False
    (repo / "code.py").write_text("x = 2\n")
    dirty = _git_state(repo)
    assert dirty["dirty"] is True and dirty["changed"] == ["code.py"] and dirty["commit"] == clean["commit"]
    assert (
        _git_state(tmp_path / "elsewhere" if (tmp_path / "elsewhere").mkdir() is None else tmp_path)["commit"] is None
    )


STUDY = """
name = "tiny"
env = "FetchReach-v4"
algo = "ddpg"
rewards = ["{vanilla}", "{axes}"]
seeds = [0, 1]
timesteps = 300
params = ["gamma=0.98"]

[evaluation]
freq = 150
episodes = 2
hold = 2

[hyperparameters]
learning_starts = 100
random_eps = 0.3
"""


def _study(tmp_path, text=STUDY):
    path = tmp_path / "study" / "study.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text.format(vanilla=VANILLA, axes=PAPER / "axes_priority.reward"))
    return path


def test_study_file_becomes_the_sweep(tmp_path):
    study = Study.load(_study(tmp_path))
    assert study.evaluation.hold == 2 and study.evaluation.threshold == 0.9 and not study.norm_reward
    kwargs = sw.study_arguments(study)
    kwargs.pop("study")
    specs = sw.plan(**kwargs, study=study)
    assert [(s.reward, s.seed) for s in specs] == [
        ("vanilla", 0),
        ("vanilla", 1),
        ("axes_priority", 0),
        ("axes_priority", 1),
    ]
    cmd = specs[0].command(resume=False)
    assert cmd[cmd.index("--algo") + 1] == "ddpg" and "--norm-reward" not in cmd
    assert cmd[cmd.index("--eval-freq") + 1] == "150" and cmd[cmd.index("--eval-episodes") + 1] == "2"
    meta = json.loads((study.dir / "sweep.json").read_text())
    assert meta["study"]["name"] == "tiny" and meta["norm_reward"] is False
    assert "random_eps: 0.3" in (study.dir / "hyperparams.yaml").read_text()


def test_study_file_errors_name_the_problem(tmp_path):
    with pytest.raises(StudyError, match="`evaluaton`"):
        Study.load(_study(tmp_path, STUDY.replace("[evaluation]", "[evaluaton]")))
    with pytest.raises(StudyError, match="does not exist"):
        Study.load(_study(tmp_path, STUDY.replace("{axes}", "missing.reward")))
    with pytest.raises(StudyError, match="not valid TOML"):
        Study.load(_study(tmp_path, "name = "))


def test_sweep_refuses_to_change_reward_normalization(tmp_path):
    sw.plan([VANILLA], out=tmp_path, env="FetchReach-v4", seeds=1, timesteps=100)
    with pytest.raises(ValueError, match="norm_reward"):
        sw.plan([VANILLA], out=tmp_path, env="FetchReach-v4", seeds=1, timesteps=100, norm_reward=True)


def test_ddpg_replaces_a_share_of_its_actions_by_random_ones():
    import gymnasium as gym

    from rewardc.studies.algos import EpsilonRandomDDPG

    def actions(eps):
        model = EpsilonRandomDDPG(
            "MultiInputPolicy",
            gym.make("FetchReach-v4"),
            random_eps=eps,
            learning_starts=0,
            seed=3,
            policy_kwargs={"net_arch": [8]},
        )
        model._last_obs = model.env.reset()
        model.num_timesteps = 1
        return np.array([model._sample_action(0)[0][0] for _ in range(400)])

    policy = actions(0.0)
    assert np.allclose(policy, policy[0]), "without noise or random actions the policy is deterministic"
    mixed = actions(0.3)
    replaced = ~np.all(np.isclose(mixed, policy[0]), axis=1)
    assert 0.22 < replaced.mean() < 0.38
    assert np.all(np.abs(mixed) <= 1.0)
    with pytest.raises(ValueError, match="random_eps"):
        EpsilonRandomDDPG("MultiInputPolicy", gym.make("FetchReach-v4"), random_eps=1.5)


def test_committed_study_files_and_cluster_configs_are_valid():
    for name in ("fetchreach-v4-ddpg", "fetchreach-v4-sac", "fetchpickandplace-v4-paper"):
        study = Study.load(REPO / "studies" / name / "study.toml")
        assert len(study.seeds) >= 5 and study.evaluation.episodes >= 50 and not study.norm_reward, name
        assert study.estimate_seconds() is not None, name
    ray = pytest.importorskip("ray")
    import yaml
    from ray.autoscaler._private.util import prepare_config, validate_config

    assert ray
    for config in ("ray-aws.yaml", "ray-onprem.yaml"):
        data = yaml.safe_load((REPO / "studies" / "fetchpickandplace-v4-paper" / config).read_text())
        validate_config(prepare_config(data))


def test_report_finds_the_study_of_a_sweep_written_elsewhere(tmp_path):
    from rewardc.studies import report as rep

    study = Study.load(_study(tmp_path))
    kwargs = sw.study_arguments(study, out=tmp_path / "elsewhere")
    kwargs.pop("study")
    sw.plan(**kwargs, study=study)
    found = rep._study(tmp_path / "elsewhere")
    assert found is not None and found.name == "tiny" and found.evaluation.hold == 2
    assert rep._study(tmp_path) is None
