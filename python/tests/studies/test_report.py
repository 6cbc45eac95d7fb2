"""`rewardc report` on a synthetic sweep whose curves, and so whose convergence table, are known by hand.

Also the trajectory helpers: the far-goal reset on a real FetchReach env, and
the per-axis reach frames on hand-made paths.
"""

# The reproducibility tests drive numpy's global generator on purpose: it is what rliable reads.
# ruff: noqa: NPY002

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import register_fetch
from rewardc.studies import report as rep
from rewardc.studies import trajectories as tr

register_fetch()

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
                for t, s in zip(STEPS, success, strict=True):
                    w.writerow([t, s, -50 * (1 - s), 0.0, 50, wall(t)])
            (d / "run.json").write_text(
                json.dumps({"timesteps": 3000, "wall_time": wall(3000), "env": "FetchReach-v4", "algo": "sac"})
            )
    (root / "sweep.json").write_text(
        json.dumps({"env": "FetchReach-v4", "algo": "sac", "order": ["fast", "vanilla", "two", "never"]})
    )
    return root


# With a hold of 3 evaluations (the default), by hand: the first index from which 3 evaluations in a row are >= 0.9.
HOLD3 = {
    "vanilla": [1500, 2000, math.inf],  # seed 2: 0.9 at 2000 and 1.0 at 3000, with 0.8 between
    "fast": [500, 1000, 1000],
    "two": [500, 1500],
    "never": [math.inf, math.inf],
}


@pytest.mark.parametrize(
    ("success", "expected"),
    [(s, t) for name, seeds in CURVES.items() for (s, _), t in zip(seeds, HOLD3[name], strict=True)],
)
def test_steps_to_converge_holds_for_three_evaluations(success, expected):
    assert rep.steps_to_converge(STEPS, success, 0.9) == expected


def test_steps_to_converge_hold_cases():
    # hold 1 is "first reaches"; a run that reaches the threshold on its last evaluation does not hold 3
    assert rep.steps_to_converge([0, 1, 2], [0, 0, 1], 0.9, hold=1) == 2
    assert rep.steps_to_converge([0, 1, 2], [0, 0, 1], 0.9, hold=3) == math.inf
    assert rep.steps_to_converge([0, 1, 2, 3], [0, 1, 1, 1], 0.9, hold=3) == 1
    assert rep.steps_to_converge([0, 1, 2, 3], [1, 1, 0, 1], 0.9, hold=2) == 0
    assert rep.steps_to_converge([], [], 0.9) == math.inf


# Resamples of the bootstraps in these tests: the intervals they check are ordered by hand (inside the
# values' range, above 0, within the t-interval), which holds for any count; the report's default is 10,000.
RESAMPLES = 200


@pytest.fixture(scope="module")
def hand_rows(tmp_path_factory):
    """The synthetic sweep's names and aggregate rows (by reward), computed once for the tests that read them."""
    names, runs = rep.load_runs(make_sweep(tmp_path_factory.mktemp("hand")))
    rows = rep.aggregate(names, runs, threshold=0.9, hold=3, resamples=RESAMPLES)
    return names, {r.reward: r for r in rows}


def test_aggregate_matches_hand_computation(hand_rows):
    names, rows = hand_rows
    assert names == ["vanilla", "fast", "two", "never"]  # vanilla first, then the sweep's order

    v = rows["vanilla"]
    assert v.steps == [1500, 2000, 3000] and v.censored == [False, False, True] and v.converged == 2
    assert v.score == pytest.approx([1 - 1500 / 3000, 1 - 2000 / 3000, 0.0])
    aucs = [rep.success_auc(STEPS, s) for s, _ in CURVES["vanilla"]]
    assert v.auc == pytest.approx(aucs)
    # IQM of 3 values trims nothing (25% of 3 rounds down to 0): the mean
    assert v.iqm_auc == pytest.approx(np.mean(aucs)) and v.mean_auc == pytest.approx(np.mean(aucs))
    assert min(aucs) <= v.ci_iqm_auc[0] <= v.iqm_auc <= v.ci_iqm_auc[1] <= max(aucs)
    assert v.poi_auc is None and v.paired_wins is None

    f = rows["fast"]
    assert f.steps == [500, 1000, 1000] and not any(f.censored)
    # fast's every run has a larger AUC than every vanilla run: P(fast > vanilla) = 1, and 3 of 3 paired wins
    assert f.poi_auc == pytest.approx(1.0) and f.paired_wins == (3, 0, 0)
    d = np.array(f.auc) - np.array(v.auc)
    assert f.paired_diff_auc == pytest.approx(d.mean()) and f.ci_paired_diff_auc[0] > 0
    assert f.paired_censored == 1 and f.paired_diff_steps is None  # vanilla seed 2 is censored

    t = rows["two"]
    assert t.seeds == [0, 1] and t.paired_censored == 0
    assert t.paired_diff_steps == pytest.approx(((500 - 1500) + (1500 - 2000)) / 2)

    n = rows["never"]
    assert n.converged == 0 and n.steps == [3000, 3000] and n.score == [0.0, 0.0] and n.iqm_score == 0.0
    # P(X > Y), by hand: the share of (never run, vanilla run) pairs in which never's AUC is larger (ties count half)
    pairs = [(a > b) + 0.5 * (a == b) for a in n.auc for b in v.auc]
    assert n.poi_auc == pytest.approx(sum(pairs) / len(pairs)) and 0 < n.poi_auc < 0.5


def _run_json(d: Path, reward: str, commit: str | None = "a" * 40, ir: str = "same", dirty: bool = False) -> None:
    record = {
        "timesteps": 3000,
        "wall_time": wall(3000),
        "env": "FetchReach-v4",
        "algo": "sac",
        "status": "finished",
        "reward": {"name": reward, "ir": {"program": ir}, "params": {}},
        "normalization": {"observations": True, "reward": False},
    }
    if commit is not None:
        record["provenance"] = {"git": {"commit": commit, "dirty": dirty}}
    (d / "run.json").write_text(json.dumps(record))


def test_report_refuses_runs_of_different_commits_unless_allowed(tmp_path, capsys):
    sweep = make_sweep(tmp_path)
    for d in sorted((sweep / "runs").glob("*/seed_*")):
        _run_json(d, d.parent.name)
    _run_json(sweep / "runs" / "fast" / "seed_1", "fast", commit="b" * 40)
    with pytest.raises(rep.MixedRunsError, match=r"git commits differ: aaaaaaaaaaaa .*bbbbbbbbbbbb \(fast/1\)"):
        rep.report(sweep, trajectories=False, resamples=200, verbose=False)
    assert not (sweep / "report" / "report.md").exists()
    assert rep.main([str(sweep), "--no-trajectories", "--resamples", "200", "-q"]) == 2
    assert "git commits differ" in capsys.readouterr().err
    md = rep.report(sweep, trajectories=False, resamples=200, verbose=False, allow_mixed=True)
    assert "Mixed runs (aggregated with `--allow-mixed`)" in md.read_text()


def test_report_refuses_a_reward_whose_ir_differs_between_seeds(tmp_path):
    sweep = make_sweep(tmp_path)
    for d in sorted((sweep / "runs").glob("*/seed_*")):
        _run_json(d, d.parent.name)
    _run_json(sweep / "runs" / "vanilla" / "seed_2", "vanilla", ir="edited")
    with pytest.raises(
        rep.MixedRunsError, match="reward `vanilla`: the IR or params differ between seeds \\[0 1\\], \\[2\\]"
    ):
        rep.report(sweep, trajectories=False, resamples=200, verbose=False)


def test_report_lists_runs_from_a_dirty_tree(tmp_path):
    sweep = make_sweep(tmp_path)
    for d in sorted((sweep / "runs").glob("*/seed_*")):
        _run_json(d, d.parent.name, dirty=d.parent.name == "two" and d.name == "seed_1")
    text = rep.report(sweep, trajectories=False, resamples=200, verbose=False).read_text()
    assert "**from a dirty tree**: two/1" in text
    assert "Training reward not normalized" in text


def _nontrivial_png(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.exists() and path.stat().st_size > 10_000, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    assert len(np.unique(img.reshape(-1, img.shape[-1])[:, :3], axis=0)) > 50  # more than a blank canvas


@pytest.fixture(scope="module")
def finished_report(tmp_path_factory):
    """The report (without trajectories) of the synthetic sweep with finished run records: the sweep and report.md.

    Written once for the tests that read it (the one from bare run records is drawn with trajectories below).
    """
    sweep = _finished(make_sweep(tmp_path_factory.mktemp("finished")))
    return sweep, rep.report(sweep, trajectories=False, resamples=RESAMPLES, verbose=False)


def test_report_writes_table_curves_and_markdown(finished_report):
    import pandas as pd

    sweep, md = finished_report
    out = sweep / "report"
    for name in ("learning_curves.png", "aggregates.png", "performance_profile.png", "probability_of_improvement.png"):
        _nontrivial_png(out / name)
    text = md.read_text()
    assert "![learning curves](learning_curves.png)" in text and "![aggregates](aggregates.png)" in text
    assert "| vanilla | 2/3 | 1,500 2,000 ≥3,000 |" in text
    assert "| never | 0/2 | ≥3,000 ≥3,000 |" in text
    assert "With 3 paired seeds no two-sided paired test can reach p < 0.05" in text
    table = pd.read_csv(out / "convergence.csv").set_index("reward")
    assert table.loc["fast", "paired_wins"] == 3 and table.loc["fast", "poi_auc"] == pytest.approx(1.0)
    assert table.loc["never", "converged"] == 0
    runs = pd.read_csv(out / "runs.csv")
    assert len(runs) == 10 and runs["censored"].sum() == 3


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
            t.save(
                sweep / "runs" / reward / f"seed_{seed}" / tr.CACHE,
                episodes=10,
                margin=[0.05] * 3,
                track="grip",
                episode_seed=tr.EPISODE_SEED,
                model_mtime=123.0,
            )
    rep.report(sweep, resamples=RESAMPLES, verbose=False)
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


# -- reproducible intervals ------------------------------------------------------------------------


def _finished(sweep: Path) -> Path:
    for d in sorted((sweep / "runs").glob("*/seed_*")):
        _run_json(d, d.parent.name)
    return sweep


def test_two_report_runs_print_identical_intervals(tmp_path):
    """rliable 1.2 resamples from numpy's global generator: the report seeds it, whatever state the caller left."""
    import shutil

    sweep = _finished(make_sweep(tmp_path / "a"))
    printed, restored = [], []
    for caller_seed in (1, 2):  # two processes whose global generators are in different states
        np.random.seed(caller_seed)
        before = np.random.get_state()
        rep.report(sweep, trajectories=False, resamples=200, verbose=False)
        after = np.random.get_state()
        restored.append(after[0] == before[0] and np.array_equal(after[1], before[1]) and after[2:] == before[2:])
        printed.append(
            ((sweep / "report" / "report.md").read_text(), (sweep / "report" / "convergence.csv").read_text())
        )
        shutil.rmtree(sweep / "report")
    assert printed[0][0] == printed[1][0]
    assert printed[0][1] == printed[1][1]
    # the caller's global state comes back as it was: the report leaks no RNG state
    assert restored == [True, True]
    # and they are bootstrap intervals with a width, which an unseeded bootstrap moves between runs
    import io

    import pandas as pd

    table = pd.read_csv(io.StringIO(printed[0][1])).set_index("reward")
    assert table.loc["vanilla", "iqm_auc_low"] < table.loc["vanilla", "iqm_auc_high"]


def test_seeded_bootstrap_reproduces_rliable_and_restores_the_callers_state():
    from rewardc.studies.report import statistics as st

    library, _, _ = st.rliable()

    scores = {"x": np.array([[0.1], [0.5], [0.2], [0.9], [0.4]])}
    mean = lambda s: np.array([np.mean(s)])  # noqa: E731
    ends = []
    for caller_seed in (3, 4):
        np.random.seed(caller_seed)
        expected_next = np.random.random()  # what the caller would draw next
        np.random.seed(caller_seed)
        with st.seeded_bootstrap():
            ends.append(library.get_interval_estimates(scores, mean, reps=300)[1]["x"].ravel().tolist())
        assert np.random.random() == expected_next
    assert ends[0] == ends[1]
    # unseeded, rliable's `random_state` alone does not fix the resamples (what the report relied on before)
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
        np.random.seed(5)
        a = library.get_interval_estimates(scores, mean, reps=300, random_state=np.random.RandomState(0))[1]["x"]
        np.random.seed(6)
        b = library.get_interval_estimates(scores, mean, reps=300, random_state=np.random.RandomState(0))[1]["x"]
    assert not np.array_equal(a, b)


# -- t-intervals of paired differences -------------------------------------------------------------

# Student t quantiles t(0.975, df), from a t table (not from the code under test)
T975 = {1: 12.706204736174698, 2: 4.302652729749464, 4: 2.7764451051977987}


def test_t_interval_by_hand():
    from rewardc.studies.report import statistics as st

    # 1..5: mean 3, sd sqrt(2.5), se sqrt(2.5 / 5) = sqrt(0.5); half width 2.776445 * 0.707107 = 1.963243
    lo, hi = st.t_interval([1, 2, 3, 4, 5])
    assert lo == pytest.approx(3 - T975[4] * math.sqrt(0.5)) and lo == pytest.approx(1.036757, abs=1e-6)
    assert hi == pytest.approx(4.963243, abs=1e-6)
    # two values 0 and 1: mean 0.5, sd sqrt(0.5), se 0.5; half width 12.7062 * 0.5
    assert st.t_interval([0.0, 1.0]) == pytest.approx((0.5 - 6.353102, 0.5 + 6.353102), abs=1e-6)
    assert st.t_interval([0.2, 0.2, 0.2]) == (0.2, 0.2)  # no spread
    assert all(math.isnan(v) for v in st.t_interval([0.3]))  # one value: no interval
    assert st.t_interval([1, float("nan"), 2, 3, 4, 5]) == st.t_interval([1, 2, 3, 4, 5])  # NaNs left out


def test_paired_differences_have_a_t_interval_wider_than_the_bootstrap(hand_rows):
    _, rows = hand_rows
    v, f, t = rows["vanilla"], rows["fast"], rows["two"]
    d = np.array(f.auc) - np.array(v.auc)
    half = T975[2] * np.std(d, ddof=1) / math.sqrt(3)
    assert f.t_paired_diff_auc == pytest.approx((d.mean() - half, d.mean() + half))
    assert f.t_paired_diff_auc[0] < f.ci_paired_diff_auc[0] and f.ci_paired_diff_auc[1] < f.t_paired_diff_auc[1]
    assert v.t_paired_diff_auc is None
    assert f.t_paired_diff_steps is None  # vanilla seed 2 is censored
    # "two" has seeds 0 and 1, both converged: steps 500 - 1500 = -1000 and 1500 - 2000 = -500
    assert t.t_paired_diff_steps == pytest.approx((-750 - T975[1] * 250, -750 + T975[1] * 250))


def test_report_states_the_t_interval_and_rests_its_conclusions_on_it(finished_report, hand_rows):
    import pandas as pd

    sweep, md = finished_report
    text = md.read_text()
    f = hand_rows[1]["fast"]  # the same evaluations: the same paired differences and t-interval
    lo, hi = f.t_paired_diff_auc
    assert "mean Δ AUC (95% t-interval; bootstrap)" in text
    assert f"3/0/0, {f.paired_diff_auc:+.3f} ({lo:,.3f} to {hi:,.3f}; " in text
    assert "**the conclusions below rest on the t-interval**" in text
    verdict = (
        "higher success AUC than vanilla"
        if lo > 0
        else "lower success AUC than vanilla"
        if hi < 0
        else "not detectable with this setup (the interval includes 0)"
    )
    assert f"- `fast`: Δ AUC {f.paired_diff_auc:+.3f}, t-interval {lo:,.3f} to {hi:,.3f}: {verdict}" in text
    table = pd.read_csv(sweep / "report" / "convergence.csv").set_index("reward")
    assert table.loc["fast", "paired_diff_auc_t_low"] == pytest.approx(lo)
    assert table.loc["fast", "paired_diff_auc_t_high"] == pytest.approx(hi)


# -- baselines epochs ------------------------------------------------------------------------------

REPO = Path(__file__).resolve().parents[3]


def _record(**fields):
    from rewardc.studies.records import RunRecord

    return RunRecord.model_validate({"env": "FetchReach-v4", "algo": "ddpg", "her": True, **fields})


def test_baselines_epoch_from_the_learners_configuration():
    from rewardc.studies.epochs import baselines_epoch

    # FetchReach: baselines' n_cycles 10; 2 episodes a cycle (rollout_batch_size 2, one worker); T = 50
    epoch = baselines_epoch(_record(hyperparams={"train_freq": [2, "episode"]}))
    assert epoch is not None and (epoch.cycles, epoch.episodes, epoch.episode_steps) == (10, 2, 50)
    assert epoch.steps == 1000 and epoch.describe() == "1,000 steps: 10 cycles x 2 episodes x 50 steps"
    # other tasks: n_cycles 50; one episode a cycle, as baselines.run with one env
    pick = baselines_epoch(_record(env="FetchPickAndPlace-v4", hyperparams={"train_freq": [1, "episode"]}))
    assert pick is not None and pick.steps == 50 * 1 * 50
    # the model's own keyword arguments win over the hyperparameters they came from
    built = baselines_epoch(
        _record(hyperparams={"train_freq": [2, "episode"]}, model_kwargs={"train_freq": [4, "episode"]})
    )
    assert built is not None and built.steps == 10 * 4 * 50
    # no baselines epoch: SAC, DDPG trained every N steps, DDPG without HER
    assert baselines_epoch(_record(algo="sac", hyperparams={"train_freq": [2, "episode"]})) is None
    assert baselines_epoch(_record(hyperparams={"train_freq": 1})) is None
    assert baselines_epoch(_record(hyperparams={"train_freq": [100, "step"]})) is None
    assert baselines_epoch(_record(her=False, hyperparams={"train_freq": [2, "episode"]})) is None


def test_the_committed_studies_epochs_come_from_their_run_records():
    from rewardc.studies.epochs import baselines_epoch
    from rewardc.studies.records import RunRecord, read_record

    ddpg = read_record(REPO / "studies/fetchreach-v4-ddpg/runs/vanilla/seed_0/run.json", RunRecord)
    sac = read_record(REPO / "studies/fetchreach-v4-sac/runs/vanilla/seed_0/run.json", RunRecord)
    epoch = baselines_epoch(ddpg)
    assert epoch is not None and epoch.steps == 1000  # not the 5,000 the study file used to say
    assert baselines_epoch(sac) is None


def test_report_draws_the_epoch_axis_only_for_a_learner_with_baselines_epochs(tmp_path):
    import matplotlib.image as mpimg

    widths = {}
    for algo, train_freq in (("ddpg", [2, "episode"]), ("sac", 1)):
        sweep = _finished(make_sweep(tmp_path / algo))
        for path in (sweep / "runs").glob("*/seed_*/run.json"):
            record = json.loads(path.read_text())
            record.update(algo=algo, her=True, hyperparams={"train_freq": train_freq})
            path.write_text(json.dumps(record))
        text = rep.report(sweep, trajectories=False, resamples=200, verbose=False).read_text()
        widths[algo] = mpimg.imread(sweep / "report" / "learning_curves.png").shape[1]
        if algo == "ddpg":  # budget 3,000 steps = 3 epochs of 1,000
            assert (
                "budget 3,000 timesteps (3.00 baselines epochs of 1,000 steps: 10 cycles x 2 episodes x 50 steps)"
                in text
            )
        else:
            assert "budget 3,000 timesteps (no epoch axis: the learner does not train in baselines' cycles" in text
    assert widths["sac"] < 0.6 * widths["ddpg"]  # one panel (timesteps) against two


def test_a_study_files_epoch_steps_sets_the_epoch_axis(tmp_path):
    """`[report] epoch_steps` (study files written before epochs were derived have it) still loads,
    and replaces the derived epoch: here SAC, which has none of its own, gets the axis."""
    sweep = _finished(make_sweep(tmp_path / "sac"))
    for path in (sweep / "runs").glob("*/seed_*/run.json"):
        record = json.loads(path.read_text())
        record.update(algo="sac", her=True, hyperparams={"train_freq": 1})
        path.write_text(json.dumps(record))
    (sweep / "study.toml").write_text(
        'name = "s"\nenv = "FetchReach-v4"\nalgo = "sac"\nrewards = ["vanilla"]\nseeds = [0]\n'
        "timesteps = 3000\n\n[report]\nepoch_steps = 1500\n"
    )
    text = rep.report(sweep, trajectories=False, resamples=200, verbose=False).read_text()
    assert "budget 3,000 timesteps (2.00 baselines epochs of 1,500 steps, as the study file sets it)" in text
