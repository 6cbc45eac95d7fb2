"""The budget planner: at least 3 evaluations after the slowest reward's probe convergence, on the study's grid."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from rewardc.studies import budget
from rewardc.studies.report.statistics import steps_to_converge

REPO = Path(__file__).resolve().parents[3]
DDPG = REPO / "studies" / "fetchreach-v4-ddpg"


def test_plan_by_hand():
    plan = budget.plan_budget({"vanilla": 1400, "manhattan": 2000, "axes": 800}, freq=200, hold=3)
    assert plan.slowest == "manhattan" and plan.converged_at == 2000
    assert plan.timesteps == 2000 + 3 * 200
    # a probe evaluated on another grid: 1,250 moves to the study's next evaluation, 1,400
    assert budget.plan_budget({"vanilla": 1250}, freq=200).timesteps == 1400 + 600
    # a longer hold needs that many evaluations after the convergence, so that it completes before the end
    assert budget.plan_budget({"vanilla": 1400}, freq=200, hold=5).timesteps == 1400 + 5 * 200


@pytest.mark.parametrize("hold", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("freq", [200, 250, 400])
def test_the_hold_of_the_slowest_probe_completes_before_the_last_evaluation(hold, freq):
    """What was too tight: a budget whose hold completes only at its last evaluation."""
    slowest = 1234.0
    plan = budget.plan_budget({"a": 500.0, "b": slowest}, freq=freq, hold=hold)
    grid = list(range(0, plan.timesteps + 1, freq))
    # a run like the slowest probe on the study's grid: below the threshold until it converges, then solved
    success = [1.0 if t >= plan.converged_at else 0.0 for t in grid]
    assert steps_to_converge(grid, success, 0.9, hold) == plan.converged_at
    completes = plan.converged_at + (hold - 1) * freq
    assert completes < grid[-1]
    assert len([t for t in grid if t > plan.converged_at]) >= budget.SPARE
    # one evaluation less would leave fewer than SPARE (or than the hold) after the convergence
    assert plan.check(plan.timesteps - freq) is not None and plan.check(plan.timesteps) is None


def test_a_probe_that_never_converged_gives_no_plan():
    with pytest.raises(budget.BudgetError, match="`manhattan` never held the threshold for 3 evaluations"):
        budget.plan_budget({"vanilla": 1400, "manhattan": math.inf}, freq=200)
    with pytest.raises(budget.BudgetError, match="no probes"):
        budget.plan_budget({}, freq=200)


def _probe(root: Path, reward: str, success: list[float], freq: int) -> Path:
    d = root / reward / "seed_0"
    d.mkdir(parents=True)
    with (d / "evaluations.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["timesteps", "success_rate", "mean_reward", "std_reward", "mean_ep_length", "wall_time"])
        for i, s in enumerate(success):
            w.writerow([i * freq, s, 0, 0, 50, i])
    (d / "run.json").write_text(json.dumps({"reward": {"name": reward}, "status": "finished"}))
    return d


def test_main_checks_a_studys_budget_against_its_probes(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text(
        'name = "s"\nenv = "FetchReach-v4"\nalgo = "ddpg"\nrewards = ["r.reward"]\nseeds = [0]\n'
        "timesteps = 2400\n[evaluation]\nfreq = 200\nhold = 3\n"
    )
    fast = _probe(tmp_path / "probes", "fast", [0, 0, 0, 1, 1, 1, 1, 1], 250)  # holds from 750
    slow = _probe(tmp_path / "probes", "slow", [0] * 8 + [1, 1, 1], 250)  # holds from 2,000
    assert budget.main(["--study", str(study), str(fast), str(slow)]) == 1
    out = capsys.readouterr()
    assert "fast: converged at 750 steps" in out.out and "slow: converged at 2,000 steps" in out.out
    assert "budget: at least 2,600 steps" in out.out
    assert "leaves 2 evaluation(s) after `slow`'s probe convergence at 2,000 steps" in out.err
    study.write_text(study.read_text().replace("timesteps = 2400", "timesteps = 2600"))
    assert budget.main(["--study", str(study), str(fast), str(slow)]) == 0
    never = _probe(tmp_path / "more", "never", [0, 1, 0, 1], 250)
    assert budget.main(["--freq", "200", str(never)]) == 2
    assert "never held the threshold" in capsys.readouterr().err


def test_the_ddpg_studys_budget_was_too_tight_by_this_plan():
    """Its seed-0 runs as probes: Manhattan converges at 2,000 of 2,400 steps, 2 evaluations before the end."""
    probes = dict(
        budget.probe_convergence(DDPG / "runs" / name / "seed_0", threshold=0.9, hold=3)
        for name in ("vanilla", "z_priority", "axes_priority", "manhattan", "axes_priority_shaped")
    )
    plan = budget.plan_budget(probes, freq=200, hold=3)
    assert plan.slowest == "manhattan" and plan.converged_at == 2000 and plan.timesteps == 2600
    assert plan.check(2400) is not None
