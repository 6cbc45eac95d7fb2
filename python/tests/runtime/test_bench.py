"""`python -m rewardc.bench`: the suite runs, checks its contenders, and writes only its own section.

These tests check results, never speed: `--quick` figures mean nothing.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rewardc
from rewardc.bench import BEGIN, END, _verify
from rewardc.bench._contenders import Bound, Contender
from rewardc.bench._report import write_report

ROOT = Path(__file__).resolve().parents[3]
HAND_WRITTEN_HEAD = "# Performance\n\nWritten by hand, above the generated section.\n"
HAND_WRITTEN_TAIL = "## Later\n\nWritten by hand, below it.\n"


def _run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rewardc.bench", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def test_quick_suite_writes_its_section_and_keeps_the_rest(tmp_path: Path) -> None:
    out = tmp_path / "performance.md"
    out.write_text(HAND_WRITTEN_HEAD)
    # Three rewards: one of each hand-written shape (sparse, weighted, manhattan).
    args = ["--quick", "--sections", "contenders", "--rewards", "vanilla,axes_priority,manhattan", "--out", str(out)]
    first = _run(*args)
    assert first.returncode == 0, first.stderr
    text = out.read_text()
    assert "left out" not in text and "disagree" not in text  # every contender computed rewardc's values
    assert text.startswith(HAND_WRITTEN_HEAD)
    assert text.count(BEGIN) == 1 and text.count(END) == 1
    for reward in ("vanilla", "axes_priority", "manhattan"):
        assert f"#### `rewards/paper/{reward}.reward`" in text
    assert "z_priority" not in text
    for row in ("Gymnasium-Robotics `compute_reward`", "numpy, by hand", "numba `@njit`", "JAX `jit` (CPU)"):
        assert row in text
    for row in ("PyTorch eager", "rewardc interpreter `evaluate`", "rewardc JIT `evaluate`", "memory floor"):
        assert row in text
    assert "| N = 1 | N = 16 | N = 256 |" in text
    assert "### Targets (issue 12)" in text and "Load average" in text
    plot = tmp_path / "performance-python.svg"
    assert plot.read_text().lstrip().startswith("<?xml") and "](performance-python.svg)" in text

    # A second run replaces the section in place and keeps what follows it.
    out.write_text(text + "\n" + HAND_WRITTEN_TAIL)
    raw = tmp_path / "raw.json"
    second = _run("--quick", "--sections", "contenders", "--rewards", "vanilla", "--out", str(out), "--json", str(raw))
    assert second.returncode == 0, second.stderr
    data = json.loads(raw.read_text())
    samples = data["seconds_per_call"]["vanilla"]["rewardc_jit"]["256"]
    assert len(samples["times"]) == data["rounds"] and min(samples["times"]) <= samples["median"] <= max(
        samples["times"]
    )
    again = out.read_text()
    assert again.startswith(HAND_WRITTEN_HEAD) and again.endswith(HAND_WRITTEN_TAIL)
    assert again.count(BEGIN) == 1 and again.count(END) == 1
    assert "axes_priority.reward" not in again


def test_unselected_sections_say_why_they_were_not_measured(tmp_path: Path) -> None:
    out = tmp_path / "perf.md"
    done = _run("--quick", "--sections", "evaluate", "--rewards", "vanilla", "--out", str(out), "--rewardc-bin", "x")
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert "HER sampling" in text and "not measured" in text


def test_bad_arguments_are_refused() -> None:
    for args in (["--sections", "nope"], ["--rewards", "nope"]):
        done = _run(*args, timeout=60)
        assert done.returncode == 2 and "unknown" in done.stderr


def test_a_contender_that_computes_something_else_is_caught() -> None:
    reward = rewardc.load(ROOT / "rewards" / "paper" / "vanilla.reward")
    rng = np.random.default_rng(0)
    goal = rng.uniform(1.0, 1.5, (64, 3))
    achieved = goal + rng.normal(0.0, 0.04, (64, 3))
    ev = reward.evaluate(achieved=achieved, goal=goal)
    reference = (ev.total, tuple(ev.terms.values()), ev.success)
    assert ev.success is not None and 0 < ev.success.sum() < 64  # both branches occur

    def contender(outputs: tuple[object, ...]) -> tuple[list[Contender], dict[str, Bound]]:
        bound = Bound(lambda i: None, lambda j: outputs)  # type: ignore[arg-type,return-value]
        return [Contender("x", "a contender", lambda pool: bound)], {"x": bound}

    _verify("vanilla", *contender(reference), reference)
    wrong_total = ev.total.copy()
    wrong_total[3] += 1e-9
    with pytest.raises(AssertionError, match="different total"):
        _verify("vanilla", *contender((wrong_total, reference[1], ev.success)), reference)
    with pytest.raises(AssertionError, match="different success"):
        _verify("vanilla", *contender((ev.total, reference[1], ~ev.success)), reference)


def test_a_file_with_one_marker_is_left_alone(tmp_path: Path) -> None:
    from rewardc.bench import Results
    from rewardc.bench._harness import Machine

    out = tmp_path / "perf.md"
    out.write_text(f"# Performance\n\n{BEGIN}\nno end marker\n")
    res = Results(machine=Machine.now(ROOT), sizes=(1,), quick=True, sections=())
    with pytest.raises(SystemExit, match="only one of the markers"):
        write_report(res, out, tmp_path / "plot.svg")
    assert out.read_text() == f"# Performance\n\n{BEGIN}\nno end marker\n"


def test_import_rewardc_does_not_import_the_benchmark_only_packages() -> None:
    # rewardc.studies.train imports torch on purpose; the package, `load` and `wrap` must not pull numba or JAX,
    # and neither must importing the suite itself (it imports them when it runs).
    code = textwrap.dedent(
        f"""
        import sys
        import numpy as np
        import rewardc
        r = rewardc.load({str(ROOT / "rewards" / "paper" / "axes_priority.reward")!r})
        x = np.ones((4, 3))
        r.evaluate(grip=x, achieved=x, goal=x)
        assert "torch" not in sys.modules, "import rewardc + load imported torch"
        rewardc.wrap
        import rewardc.bench
        bad = sorted(m for m in sys.modules if m.split(".")[0] in ("numba", "jax", "jaxlib", "llvmlite"))
        assert not bad, bad
        print("ok")
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def test_a_contender_that_computes_something_else_is_left_out_and_said(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses

    import rewardc.bench as bench
    from rewardc.bench import _contenders

    def right_and_wrong(name: str, shape: Any, rewards: dict[str, Any], **_: Any) -> list[Contender]:
        def off_by_one(*args: Any) -> Any:
            total, terms, success = shape.numpy(*args)
            return total + 1.0, terms, success

        wrong = _contenders._numpy(rewards["jit"], dataclasses.replace(shape, numpy=off_by_one))
        wrong.key, wrong.label = "wrong", "a wrong contender"
        return [_contenders._numpy(rewards["jit"], shape), wrong]

    monkeypatch.setattr(bench, "build_contenders", right_and_wrong)
    res = bench.run(sections=("contenders",), quick=True, rewards=("vanilla",))
    assert "numpy" in res.table["vanilla"] and "wrong" not in res.table["vanilla"]
    assert "a wrong contender computes a different total for `vanilla`" in res.failures["wrong"]


# The backends section: its own markers, its checks of the hand-written references.


def test_the_backends_section_writes_only_its_own_part(tmp_path: Path) -> None:
    from rewardc.bench.backends import BEGIN as BACKENDS_BEGIN
    from rewardc.bench.backends import END as BACKENDS_END

    out = tmp_path / "performance.md"
    main_part = f"{BEGIN}\nthe other sections' figures\n{END}\n"
    out.write_text(HAND_WRITTEN_HEAD + "\n" + main_part + "\n" + HAND_WRITTEN_TAIL)
    # One paper reward and the Playground one: every framework's rows, at one tiny N.
    args = ["--quick", "--section", "backends", "--backend-rewards", "axes_priority,CartpoleBalance"]
    done = _run(*args, "--out", str(out))
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert text.startswith(HAND_WRITTEN_HEAD) and main_part in text and HAND_WRITTEN_TAIL in text
    assert text.count(BACKENDS_BEGIN) == 1 and text.count(BACKENDS_END) == 1
    assert "left out" not in text and "failed" not in text
    for row in ("rewardc-JAX", "hand-written `jnp`", "rewardc-torch (`rewardc.torch.compile`), eager"):
        assert row in text
    for row in ("hand-written torch, eager", "rewardc CPU JIT `Reward.evaluate`", "`evaluate_into`"):
        assert row in text
    assert "#### axes_priority" in text and "#### CartpoleBalance" in text and "Ant-v5" not in text
    assert "### Goals (issue 18)" in text and "XLA compile" in text and "Load average" in text
    assert "`--quick`" in text  # a quick run says its figures are not to be quoted
    plot = tmp_path / "performance-backends.png"
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and "](performance-backends.png)" in text

    # A run of the other sections keeps the backends part.
    again = _run("--quick", "--sections", "evaluate", "--rewards", "vanilla", "--out", str(out), "--rewardc-bin", "x")
    assert again.returncode == 0, again.stderr
    text2 = out.read_text()
    backends_part = text[text.index(BACKENDS_BEGIN) : text.index(BACKENDS_END)]
    assert backends_part in text2 and "the other sections' figures" not in text2


def test_a_hand_written_reference_that_computes_something_else_is_left_out(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses

    from rewardc.bench import _references, backends

    right = _references.REFERENCES["vanilla"]

    def off(xp: Any, to_float: Any, inputs: Any, params: Any) -> Any:
        total, terms, success = right.compute(xp, to_float, inputs, params)
        return total, terms, ~success

    monkeypatch.setitem(backends.REFERENCES, "vanilla", dataclasses.replace(right, compute=off))
    res = backends.run_backends(ROOT, quick=True, rewards=("vanilla",))
    rows = res.table["vanilla"]
    assert "jax_rewardc" in rows and "torch_rewardc" in rows and "cpu_evaluate" in rows
    assert "jax_hand" not in rows and "torch_hand" not in rows
    assert "success" in res.left_out["vanilla: jax_hand"] and "left out" in res.left_out["vanilla: torch_hand"]


def test_a_reward_with_a_wide_vector_also_runs_with_ordered_sums_true() -> None:
    from rewardc.bench import backends

    res = backends.run_backends(ROOT, quick=True, rewards=("Ant-v5",), sizes=(256,))
    rows = res.table["Ant-v5"]
    assert {"jax_rewardc", "jax_rewardc_ordered", "torch_rewardc", "torch_rewardc_ordered", "jax_hand"} <= set(rows)
    assert not res.left_out, res.left_out
    # The paper's rewards have no input wider than 8 lanes: the same code, not timed twice.
    assert not backends._wide(rewardc.load(ROOT / "rewards" / "paper" / "axes_priority.reward"))


def test_the_gpu_script_skips_what_it_cannot_run() -> None:
    # No GPU here: the JAX and torch rows are skipped with their reasons, the CPU JIT's measured.
    script = ROOT / "bench" / "gpu.sh"
    done = subprocess.run(
        ["bash", str(script)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**__import__("os").environ, "GPU_BENCH_ARGS": "--quick --backend-rewards vanilla"},
    )
    assert done.returncode == 0, done.stderr
    import torch

    if torch.cuda.is_available():
        pytest.skip("a CUDA device is here: the script measures it")
    assert "JAX has no GPU here" in done.stdout and "torch sees no CUDA device" in done.stdout
    assert "rewardc CPU JIT `Reward.evaluate`" in done.stdout
