"""`rewardc report` on a synthetic sweep whose curves, and so whose convergence table, are known by hand.

Also the trajectory helpers: the far-goal reset on a real FetchReach env, and
the per-axis reach frames on hand-made paths.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rewardc import report as rep
from rewardc import trajectories as tr

STEPS = [0, 500, 1000, 1500, 2000, 2500, 3000]
# reward -> per seed: success rates at STEPS, and (by hand) the timestep from which they stay >= 0.9
CURVES = {
    "vanilla": [
        ([0, 0, 0.5, 0.9, 1, 1, 1], 1500),
        ([0, 0, 0, 0.5, 0.95, 1, 1], 2000),
        ([0, 0.9, 0.2, 0.6, 0.9, 0.8, 1.0], 3000),  # reaches 0.9 at 500 but does not keep it until 3000
    ],
    "fast": [
        ([0, 0.9, 1, 1, 1, 1, 1], 500),
        ([0, 0.5, 0.9, 1, 1, 1, 1], 1000),
        ([0, 0.5, 0.9, 1, 1, 1, 1], 1000),
    ],
    "two": [
        ([0, 1, 1, 1, 1, 1, 1], 500),
        ([0, 0, 0, 0.9, 1, 1, 1], 1500),
    ],
    "never": [
        ([0.5] * 7, math.inf),
        ([0, 0, 0, 0, 0, 0.9, 0.8], math.inf),  # ends below the threshold
    ],
}


def wall(t: float) -> float:
    """The fabricated wall clock: 5 s of start-up, then 100 steps/s."""
    return 5.0 + t / 100.0


def make_sweep(root: Path) -> Path:
    for reward, seeds in CURVES.items():
        for seed, (success, _) in enumerate(seeds):
            d = root / "runs" / reward / f"seed_{seed}"
            d.mkdir(parents=True)
            with (d / "evaluations.csv").open("w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["timesteps", "success_rate", "mean_reward", "std_reward", "mean_ep_length", "wall_time"])
                for t, s in zip(STEPS, success):
                    w.writerow([t, s, -50 * (1 - s), 0.0, 50, wall(t)])
            (d / "run.json").write_text(json.dumps({"timesteps": 3000, "wall_time": wall(3000), "env": "FetchReach-v4", "algo": "sac"}))
    (root / "sweep.json").write_text(json.dumps({"env": "FetchReach-v4", "algo": "sac", "order": ["fast", "vanilla", "two", "never"]}))
    return root


@pytest.mark.parametrize(
    "success, expected",
    [(s, t) for seeds in CURVES.values() for s, t in seeds] + [([], math.inf), ([1.0], 0)],
)
def test_steps_to_converge(success, expected):
    assert rep.steps_to_converge(STEPS[: len(success)], success, 0.9) == expected


def test_bootstrap_ci_hand_cases():
    assert rep.bootstrap_ci([1000, 1000, 1000]) == (1000, 1000)
    # Two values a < b: the bootstrap mean is a, (a+b)/2 or b with probabilities 1/4, 1/2, 1/4,
    # so its 2.5th and 97.5th percentiles are a and b.
    assert rep.bootstrap_ci([500, 1500]) == (500, 1500)
    lo, hi = rep.bootstrap_ci([1, 2, 3, 4, 5, 6, 7, 8])
    assert 1 < lo < 4.5 < hi < 8


def test_convergence_table_matches_hand_computation(tmp_path):
    names, runs = rep.load_runs(make_sweep(tmp_path))
    assert names == ["vanilla", "fast", "two", "never"]  # vanilla first, then the sweep's order
    rows = {r.reward: r for r in rep.convergence_table(names, runs, threshold=0.9)}

    v = rows["vanilla"]
    assert v.steps == [1500, 2000, 3000]
    assert v.mean_steps == pytest.approx(6500 / 3)
    assert v.mean_epochs == pytest.approx(6500 / 3 / 2500)
    assert (v.converged, v.seeds, v.censored) == (3, 3, False)
    assert v.ratio_to_vanilla == pytest.approx(1.0)
    assert v.ci_steps[0] >= 1500 and v.ci_steps[1] <= 3000
    assert v.wall_to_converge == [wall(1500), wall(2000), wall(3000)]
    assert v.mean_wall_total == pytest.approx(wall(3000))
    assert v.final_success == pytest.approx(1.0)

    f = rows["fast"]
    assert f.steps == [500, 1000, 1000]
    assert f.mean_steps == pytest.approx(2500 / 3)
    assert f.ratio_to_vanilla == pytest.approx((2500 / 3) / (6500 / 3))  # 0.385: "almost thrice as fast"
    assert f.ci_ratio[0] <= f.ratio_to_vanilla <= f.ci_ratio[1]
    assert f.ci_ratio[0] >= 500 / 3000 and f.ci_ratio[1] <= 1000 / 1500

    t = rows["two"]
    assert t.steps == [500, 1500] and t.mean_steps == 1000
    assert t.ci_steps == (500, 1500)

    n = rows["never"]
    assert (n.converged, n.censored) == (0, True)
    assert n.steps == [3000, 3000]  # censored at the budget
    assert n.ci_steps == (3000, 3000)
    assert n.final_success == pytest.approx((0.5 + 0.8) / 2)
    assert n.steps_per_second == pytest.approx(2 * 3000 / (2 * wall(3000)))


def _nontrivial_png(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.exists() and path.stat().st_size > 10_000, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    assert len(np.unique(img.reshape(-1, img.shape[-1])[:, :3], axis=0)) > 50  # more than a blank canvas


def test_report_writes_table_curves_and_markdown(tmp_path):
    sweep = make_sweep(tmp_path)
    md = rep.report(sweep, trajectories=False, resamples=2000, verbose=False)
    out = sweep / "report"
    _nontrivial_png(out / "learning_curves.png")
    text = md.read_text()
    assert "![learning curves](learning_curves.png)" in text
    assert "| vanilla | 3/3 | 2,167 (" in text
    assert "| never | 0/2 | >= 3,000 (3,000-3,000)" in text
    with (out / "convergence.csv").open() as f:
        table = {r["reward"]: r for r in csv.DictReader(f)}
    assert float(table["fast"]["ratio_to_vanilla"]) == pytest.approx(2500 / 6500)
    assert table["never"]["censored"] == "True"
    data = json.loads((out / "convergence.json").read_text())
    assert data["threshold"] == 0.9 and [r["reward"] for r in data["rows"]] == ["vanilla", "fast", "two", "never"]


def test_reach_frames_by_hand():
    goal = np.array([[1.0, 1.0, 1.0]])
    path = np.zeros((1, 5, 3))
    path[0, :, 0] = [0.0, 0.5, 0.99, 1.0, 1.0]  # x within 2 cm from frame 2
    path[0, :, 1] = [0.0, 0.0, 0.0, 0.0, 0.985]  # y from frame 4
    path[0, :, 2] = [0.0, 0.0, 0.0, 0.0, 0.0]  # z never
    frames = tr.reach_frames(path, goal, tolerance=0.02)
    assert frames[0, 0] == 2 and frames[0, 1] == 4 and np.isnan(frames[0, 2])


def test_far_goal_reset_is_far_on_every_axis_and_reproducible():
    import gymnasium as gym

    env = gym.make("FetchReach-v4")
    try:
        goals = []
        for seed in range(5):
            obs, info = tr.far_goal_reset(env, seed, margin=0.06)
            grip, goal = obs["observation"][:3], obs["desired_goal"]
            assert np.all(np.abs(goal - grip) > 0.06)
            assert np.array_equal(goal, env.unwrapped.goal)
            assert info["goal_draws"] >= 1
            goals.append(goal)
        again, _ = tr.far_goal_reset(env, 0, margin=0.06)
        assert np.array_equal(again["desired_goal"], goals[0])
        with pytest.raises(RuntimeError, match="no goal farther"):
            tr.far_goal_reset(env, 0, margin=0.5, max_tries=50)  # FetchReach goals are within 15 cm per axis
    finally:
        env.close()


def test_trajectory_figures_from_recorded_episodes(tmp_path):
    """The figure code on recorded episodes of a scripted policy (no training needed)."""

    class Toward:
        """Moves along one axis at a time: x first, then z, then y (a Manhattan-like path)."""

        def __init__(self, order):
            self.order = order

        def predict(self, obs, deterministic=True):
            d = obs["desired_goal"][0] - obs["observation"][0, :3]
            action = np.zeros((1, 4), dtype=np.float32)
            for axis in self.order:
                if abs(d[axis]) > 0.01:
                    action[0, axis] = np.clip(d[axis] * 20, -1, 1)
                    break
            return action, None

    recorded = {
        "manhattan": [tr.record_episodes(Toward((0, 2, 1)), "FetchReach-v4", episodes=3)],
        "straight": [tr.record_episodes(Toward((1, 0, 2)), "FetchReach-v4", episodes=3)],
    }
    t = recorded["manhattan"][0]
    assert t.grip.shape == (3, 51, 3) and t.goal.shape == (3, 3)
    frames = t.reach_frames(0.02)
    reached = ~np.isnan(frames).any(axis=1)
    assert reached.sum() >= 2
    ok = frames[reached]
    assert np.all(ok[:, 0] < ok[:, 2]) and np.all(ok[:, 2] < ok[:, 1])  # x, then z, then y
    rep.plot_trajectories_3d(list(recorded), recorded, tmp_path / "t3d.png", env="FetchReach-v4")
    rep.plot_axis_frames(list(recorded), recorded, tmp_path / "frames.png", env="FetchReach-v4", tolerance=0.02)
    _nontrivial_png(tmp_path / "t3d.png")
    _nontrivial_png(tmp_path / "frames.png")
    t.save(tmp_path / "t.npz", episodes=3)
    loaded, meta = tr.Trajectories.load(tmp_path / "t.npz")
    assert meta == {"episodes": 3} and np.array_equal(loaded.grip, t.grip)


def test_success_auc_by_hand():
    assert rep.success_auc([0, 500, 1000], [0, 1, 1]) == pytest.approx((0.5 * 500 + 1 * 500) / 1000)
    assert rep.success_auc([0, 1000], [1, 1]) == 1.0
    assert rep.success_auc([0], [0.5]) == 0.5


def test_ratio_to_vanilla_is_a_bound_or_undefined_when_runs_are_censored(tmp_path):
    names, runs = rep.load_runs(make_sweep(tmp_path))
    rows = {r.reward: r for r in rep.convergence_table(names, runs, threshold=0.9)}
    assert rows["never"].ratio_bound == ">=" and rows["never"].ratio_to_vanilla == pytest.approx(3000 / (6500 / 3))
    assert rows["fast"].ratio_bound == ""
    # with `never` as the reference, which never converges: `fast` is at most this fast, `never` has no ratio
    rows = {r.reward: r for r in rep.convergence_table(names, runs, threshold=0.9, vanilla="never")}
    assert rows["fast"].ratio_bound == "<=" and rows["fast"].ratio_to_vanilla == pytest.approx((2500 / 3) / 3000)
    assert rows["vanilla"].ratio_bound == "<="
    assert rows["never"].ratio_to_vanilla == pytest.approx(1.0)


def test_report_draws_trajectories_from_recorded_episodes_without_models(tmp_path):
    """A committed study has `trajectories.npz` but no `model.zip`: the report still draws Fig. 6 and 7."""
    sweep = make_sweep(tmp_path)
    rng = np.random.default_rng(0)
    for reward in ("vanilla", "fast"):
        for seed in range(3):
            goal = rng.uniform(1.2, 1.4, size=(10, 3))
            start = goal + 0.105
            path = start[:, None, :] + (goal - start)[:, None, :] * np.linspace(0, 1, 51)[None, :, None]
            t = tr.Trajectories(grip=path, achieved=path, goal=goal, success=np.ones(10, bool))
            t.save(sweep / "runs" / reward / f"seed_{seed}" / tr.CACHE, episodes=10, margin=[0.05] * 3,
                   track="grip", episode_seed=tr.EPISODE_SEED, model_mtime=123.0)
    rep.report(sweep, resamples=500, verbose=False)
    out = sweep / "report"
    _nontrivial_png(out / "trajectories_3d.png")
    _nontrivial_png(out / "axis_reach_frames.png")
    text = (out / "report.md").read_text()
    assert "| vanilla | " in text.split("## Trajectories")[1]
    assert "No model for: two seed 0, two seed 1, never seed 0, never seed 1." in text
    with (out / "axis_reach_frames.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 3 * 10
    # straight lines from 10.5 cm away on every axis: within 2 cm once 0.105 * (1 - k / 50) <= 0.02, k >= 40.5
    assert {r["frame_x"] for r in rows} == {"41"}
