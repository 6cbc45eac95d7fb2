"""`rewardc train`: a real short SAC+HER run on FetchReach-v4, checkpoints and resume, hyperparameters, CLI."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import PAPER
from rewardc.studies import hyperparams
from rewardc.studies.train import EVALUATION_COLUMNS, main, train

AXES = PAPER / "axes_priority.reward"


def read_csv(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """SAC + HER on FetchReach-v4 with axes_priority: 2000 steps, evaluated every 500, checkpointed every 1000."""
    out = tmp_path_factory.mktemp("axes")
    result = train(
        AXES,
        out=out,
        env="FetchReach-v4",
        algo="sac",
        timesteps=2000,
        seed=0,
        eval_freq=500,
        eval_episodes=5,
        checkpoint_freq=1000,
        progress_bar=False,
    )
    return out, result


@pytest.mark.slow
def test_run_writes_its_files(run):
    out, result = run
    assert result.timesteps == 2000 and result.model_path == out / "model.zip"
    for name in (
        "run.json",
        "evaluations.csv",
        "progress.csv",
        "model.zip",
        "vecnormalize.pkl",
        "checkpoints/latest.json",
    ):
        assert (out / name).is_file(), name
    assert any((out / "tb").glob("events.out.tfevents.*"))

    evaluations = read_csv(out / "evaluations.csv")
    assert list(evaluations[0]) == list(EVALUATION_COLUMNS)
    assert [int(r["timesteps"]) for r in evaluations] == [0, 500, 1000, 1500, 2000]
    assert all(0.0 <= float(r["success_rate"]) <= 1.0 for r in evaluations)
    wall = [float(r["wall_time"]) for r in evaluations]
    assert wall == sorted(wall) and wall[0] > 0

    progress = read_csv(out / "progress.csv")
    assert len(progress) >= 5
    columns = set(progress[0])
    assert {
        "eval/success_rate",
        "eval/mean_reward",
        "rewardc/term/sparse",
        "rewardc/term/axes",
        "rollout/success_rate",
    } <= columns
    assert {"train/actor_loss", "eval/term/axes"} <= columns
    terms = [float(r["rewardc/term/axes"]) for r in progress if r["rewardc/term/axes"]]
    assert terms and all(t <= 0 for t in terms)

    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "finished" and record["timesteps_done"] == 2000
    assert record["reward"]["name"] == "axes_priority" and record["reward"]["path"] == str(AXES.resolve())
    assert record["reward"]["ir"]["name"] == "axes_priority" and record["reward"]["params"]["weights"] == [
        10.0,
        5.0,
        1.0,
    ]
    assert (record["env"], record["algo"], record["seed"], record["her"]) == ("FetchReach-v4", "sac", 0, True)
    assert record["hyperparams"]["gamma"] == 0.95 and "sac.yml FetchReach-v1" in record["hyperparam_sources"]["gamma"]
    assert record["model_kwargs"]["buffer_size"] == 2000  # the zoo's 1e6, capped at the run
    for dist in ("python", "rewardc", "stable-baselines3", "torch", "gymnasium", "gymnasium-robotics", "mujoco"):
        assert dist in record["versions"], dist
    assert record["final_evaluation"]["timesteps"] == 2000


@pytest.mark.slow
def test_resume_continues_the_timestep_count(run):
    out, _ = run
    before = read_csv(out / "evaluations.csv")
    result = train(
        AXES,
        out=out,
        timesteps=2500,
        seed=0,
        eval_freq=500,
        eval_episodes=5,
        checkpoint_freq=1000,
        resume=True,
        progress_bar=False,
    )
    assert result.timesteps == 2500
    after = read_csv(out / "evaluations.csv")
    assert after[: len(before)] == before and [int(r["timesteps"]) for r in after[len(before) :]] == [2500]
    assert float(after[-1]["wall_time"]) > float(before[-1]["wall_time"])
    record = json.loads((out / "run.json").read_text())
    assert record["timesteps_done"] == 2500 and len(record["resumed"]) == 1
    assert json.loads((out / "checkpoints/latest.json").read_text())["timesteps"] == 2500
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(out / "model.zip", device="cpu")
    assert data["num_timesteps"] == 2500


@pytest.mark.slow
def test_resume_after_a_crash_drops_what_came_after_the_checkpoint(run):
    """Resuming from an older checkpoint (as after a crash) continues from it and keeps the logs consistent."""
    out, _ = run
    ckpts = sorted(p.name for p in (out / "checkpoints").glob("step_*"))
    assert ckpts == ["step_2000", "step_2500"]  # keep_checkpoints=2
    latest = json.loads((out / "checkpoints/latest.json").read_text())
    (out / "checkpoints/latest.json").write_text(json.dumps({**latest, "timesteps": 2000, "dir": "step_2000"}))
    result = train(
        AXES,
        out=out,
        timesteps=2500,
        seed=0,
        eval_freq=500,
        eval_episodes=5,
        checkpoint_freq=1000,
        resume=True,
        progress_bar=False,
    )
    assert result.timesteps == 2500
    steps = [int(r["timesteps"]) for r in read_csv(out / "evaluations.csv")]
    assert steps == [0, 500, 1000, 1500, 2000, 2500]
    logged = [int(r["time/total_timesteps"]) for r in read_csv(out / "progress.csv") if r["time/total_timesteps"]]
    assert max(logged) == 2500 and logged.count(2500) <= 2


@pytest.mark.slow
def test_refuses_to_overwrite_or_mix_runs(run, paper):
    out, _ = run
    with pytest.raises(FileExistsError, match="--resume"):
        train(AXES, out=out, timesteps=100)
    with pytest.raises(ValueError, match="algo"):
        train(AXES, out=out, algo="td3", timesteps=2500, resume=True)
    with pytest.raises(ValueError, match="reward"):
        train(PAPER / "vanilla.reward", out=out, timesteps=2500, resume=True)
    with pytest.raises(ValueError, match=r"hyperparameters differ.*batch_size"):
        train(AXES, out=out, timesteps=2500, resume=True, overrides={"batch_size": 64})


@pytest.mark.slow
def test_cli_short_run(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(
        [
            str(PAPER / "vanilla.reward"),
            "--timesteps",
            "300",
            "--eval-freq",
            "0",
            "--eval-episodes",
            "2",
            "--hp",
            "learning_starts=100",
            "--hp",
            "replay_buffer_kwargs.n_sampled_goal=2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "timesteps" in printed and "model:" in printed
    record = json.loads((out / "run.json").read_text())
    assert record["hyperparams"]["learning_starts"] == 100
    assert record["hyperparams"]["replay_buffer_kwargs"] == {"goal_selection_strategy": "future", "n_sampled_goal": 2}
    assert record["hyperparam_sources"]["learning_starts"] == "--hp"
    assert [int(r["timesteps"]) for r in read_csv(out / "evaluations.csv")] == [300]  # --eval-freq 0: at the end only


def test_cli_is_a_rewardc_subcommand(tmp_path, capsys):
    from rewardc.cli import SUBCOMMANDS, run

    assert "train" in SUBCOMMANDS
    with pytest.raises(SystemExit):
        run(["train", "--help"])
    assert "rewardc train" in capsys.readouterr().out
    code = run(["train", str(tmp_path / "missing.reward"), "--out", str(tmp_path / "x")])
    assert code == 2 and "missing.reward" in capsys.readouterr().err


def test_cli_reports_compile_errors(tmp_path, capsys):
    bad = tmp_path / "bad.reward"
    bad.write_text("reward bad\nterm t = nope\n")
    assert main([str(bad), "--out", str(tmp_path / "run")]) == 2
    assert "nope" in capsys.readouterr().err


def test_hyperparameter_defaults_and_sources():
    reach = hyperparams.defaults("FetchReach-v4", "sac")
    assert reach["policy"] == "MultiInputPolicy" and reach["batch_size"] == 256 and reach["learning_starts"] == 1000
    assert reach["policy_kwargs"] == {"net_arch": [64, 64]} and reach["normalize"] is True
    assert all("rl-baselines3-zoo" in s for s in reach.sources.values())
    assert hyperparams.defaults("FetchReach-v4", "tqc")["policy_kwargs"] == {"net_arch": [64, 64], "n_critics": 1}
    td3 = hyperparams.defaults("FetchReach-v4", "td3")
    assert td3["noise_type"] == "normal" and "ent_coef" not in td3 and "carried over" in td3.sources["gamma"]
    push = hyperparams.defaults("FetchPickAndPlace-v4", "tqc")
    assert push["batch_size"] == 2048 and push["tau"] == 0.05 and push["policy_kwargs"]["net_arch"] == [512] * 3
    assert "FetchPickAndPlace-v1" in push.sources["batch_size"]
    with pytest.raises(ValueError, match="ppo"):
        hyperparams.defaults("FetchReach-v4", "ppo")


def test_hyperparameter_files(tmp_path):
    flat = tmp_path / "flat.yaml"
    flat.write_text(
        "batch_size: 512\npolicy_kwargs:\n  net_arch: [256, 256, 256]\nreplay_buffer_kwargs:\n  n_sampled_goal: 8\n"
    )
    hp = hyperparams.resolve("FetchReach-v4", "sac", hyperparams.load_file(flat, "FetchReach-v4"), source=str(flat))
    assert hp["batch_size"] == 512 and hp.sources["batch_size"] == str(flat)
    assert hp["policy_kwargs"] == {"net_arch": [256, 256, 256]}
    assert hp["replay_buffer_kwargs"] == {"goal_selection_strategy": "future", "n_sampled_goal": 8}
    zoo = tmp_path / "zoo.yml"
    zoo.write_text(
        'FetchReach-v1:\n  gamma: 0.98\n  policy_kwargs: "dict(net_arch=[128, 128], n_critics=1)"\n'
        "FetchPush-v1:\n  gamma: 0.5\n"
    )
    hp = hyperparams.resolve("FetchReach-v4", "tqc", hyperparams.load_file(zoo, "FetchReach-v4"))
    assert hp["gamma"] == 0.98 and hp["policy_kwargs"] == {"net_arch": [128, 128], "n_critics": 1}


def test_shaping_discount_follows_the_agent(tmp_path):
    """A shaping term is potential-based only with the agent's own gamma."""
    import warnings

    import rewardc
    from rewardc.studies.train.run import _align_discount

    shaped = rewardc.load(PAPER / "axes_priority_shaped.reward")
    assert _align_discount(shaped, 0.98, None).params["gamma"] == 0.98
    assert _align_discount(shaped, shaped.params["gamma"], None) is shaped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        kept = _align_discount(shaped, 0.98, {"gamma": 0.95})
    assert kept.params["gamma"] == 0.95 and "not potential-based" in str(caught[0].message)
    plain = rewardc.load(PAPER / "axes_priority.reward")
    assert _align_discount(plain, 0.5, None) is plain
