"""The report of ``rewardc.bench``: its section of ``docs/performance.md`` and the log-log plot."""

from __future__ import annotations

import dataclasses
import json
import os
import statistics
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._contenders import LABELS
from ._harness import FRESH_FROM_N, FRESH_POOL_BYTES, Stats
from ._rust import THREADS_ENV

if TYPE_CHECKING:
    from . import Results

__all__ = ["log_log_panels", "render", "replace_section", "write_report"]

#: The rows of the per-reward tables, in this order (what a run measured; the rest is left out).
ORDER = (
    "gym",
    "numpy",
    "numba",
    "jax",
    "torch",
    "torch_compile",
    "rewardc_interp",
    "rewardc_jit",
    "rewardc_into",
    "rust_interp",
    "rust_jit",
    "rust_jit_threads",
    "floor",
    "rust_floor",
)
RUST_LABELS = {
    "rust_interp": "rewardc interpreter, from Rust (`rewardc bench`)",
    "rust_jit": "rewardc JIT, from Rust (`rewardc bench`)",
    "rust_jit_threads": "rewardc JIT, from Rust, default threads (`rewardc bench`: `jit-threads`)",
    "rust_floor": "memory floor, from Rust (`rewardc bench`: a streaming sum, same buffers)",
}
#: Colour, line style and width of each contender in the plot: rewardc in reds, from Rust dashed, floors black.
STYLES = {
    "gym": ("tab:gray", "-", 1.2),
    "numpy": ("tab:blue", "-", 1.2),
    "numba": ("tab:orange", "-", 1.2),
    "jax": ("tab:green", "-", 1.2),
    "torch": ("tab:olive", "-", 1.2),
    "torch_compile": ("tab:cyan", "-", 1.2),
    "rewardc_interp": ("tab:brown", "-", 1.6),
    "rewardc_jit": ("tab:red", "-", 2.2),
    "rewardc_into": ("tab:purple", "-", 2.2),
    "rust_interp": ("tab:brown", "--", 1.2),
    "rust_jit": ("tab:red", "--", 1.6),
    "rust_jit_threads": ("tab:pink", "--", 1.6),
    "floor": ("black", ":", 1.4),
    "rust_floor": ("black", "-.", 1.0),
}
RUST_BACKENDS = {
    "rust_interp": "interp",
    "rust_jit": "jit",
    "rust_jit_threads": "jit-threads",
    "rust_floor": "memory-floor",
}


def _us(seconds: float) -> str:
    us = seconds * 1e6
    if us < 10:
        return f"{us:.2f}"
    if us < 100:
        return f"{us:.1f}"
    return f"{us:,.0f}"


def _cell(s: Stats) -> str:
    return f"{_us(s.median)} ({_us(s.q1)}-{_us(s.q3)})"


def _n(n: int) -> str:
    return "10^6" if n == 1_000_000 else f"{n:,}"


def _rust_stats(res: Results, reward: str) -> dict[str, dict[int, Stats]]:
    """The Rust figures as seconds per call, over the processes (median, quartiles)."""
    out: dict[str, dict[int, Stats]] = {}
    runs = res.rust.get(reward, [])
    for key, backend in RUST_BACKENDS.items():
        for n in res.sizes:
            values = [r.ns[(backend, n)] * n * 1e-9 for r in runs if (backend, n) in r.ns]
            if values:
                out.setdefault(key, {})[n] = Stats.of(values)
    return out


def _rows(res: Results, reward: str) -> dict[str, dict[int, Stats]]:
    rows = dict(res.table.get(reward, {}))
    rows.update(_rust_stats(res, reward))
    return {k: rows[k] for k in ORDER if k in rows}


def _label(res: Results, key: str) -> str:
    return RUST_LABELS.get(key) or res.labels.get(key) or LABELS.get(key, key)


def _table(res: Results, reward: str) -> list[str]:
    rows = _rows(res, reward)
    if not rows:
        return []
    lines = [
        "| contender | " + " | ".join(f"N = {_n(n)}" for n in res.sizes) + " |",
        "|---|" + "---:|" * len(res.sizes),
    ]
    for key, by_n in rows.items():
        cells = [_cell(by_n[n]) if n in by_n else "" for n in res.sizes]
        lines.append(f"| {_label(res, key)} | " + " | ".join(cells) + " |")
    return lines


def _fmt_s(seconds: float) -> str:
    return f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def _compile_table(res: Results) -> list[str]:
    if not res.load_s:
        return []
    keys = [k for k in ("numba", "jax", "torch_compile") if any(k in f for f in res.first_calls.values())]
    head = ["reward", "`rewardc.load` (parse, check, lower, JIT)", "`rewardc bench` compile (Rust)"]
    head += [f"{res.labels.get(k, k)}: first call, N = {_n(res.sizes[0])}" for k in keys]
    head += [f"{res.labels.get(k, k)}: first calls, all N" for k in keys if k != "numba"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for reward, load_s in res.load_s.items():
        runs = res.rust.get(reward, [])
        rust = f"{statistics.median(r.compile_ms for r in runs):.2f} ms" if runs else ""
        firsts = res.first_calls.get(reward, {})
        cells = [reward, _fmt_s(load_s), rust]
        cells += [_fmt_s(firsts[k][res.sizes[0]]) if k in firsts else "" for k in keys]
        cells += [_fmt_s(sum(firsts[k].values())) if k in firsts else "" for k in keys if k != "numba"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _record_dict(record: Any) -> dict[str, Any]:
    if dataclasses.is_dataclass(record) and not isinstance(record, type):
        return dataclasses.asdict(record)
    if isinstance(record, dict):
        return dict(record)
    if hasattr(record, "_asdict"):
        return dict(record._asdict())
    return {"value": record}


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)) and v and all(isinstance(x, float) for x in v):
        return ", ".join(f"{x:.4g}" for x in v)
    return str(v).replace("|", "\\|")


def records(result: Any) -> list[dict[str, Any]]:
    """Another benchmark's result as rows: a list of dataclasses or dicts, or a dict of them."""
    if result is None:
        return []
    if isinstance(result, dict) and all(isinstance(v, (dict, list, tuple)) for v in result.values()):
        return [{"case": k, **_record_dict(v)} for k, v in result.items()]
    if isinstance(result, Iterable) and not isinstance(result, (str, bytes, dict)):
        return [_record_dict(r) for r in result]
    return [_record_dict(result)]


def _records_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    if not rows:
        return []
    columns: list[str] = []
    for row in rows:
        columns += [c for c in row if c not in columns]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        lines.append("| " + " | ".join(_value(row.get(c, "")) for c in columns) + " |")
    return lines


def _find(rows: Sequence[dict[str, Any]], want: dict[str, Any], field_names: Sequence[str]) -> float | None:
    """The first numeric field among ``field_names`` of the first row matching ``want``."""
    for row in rows:
        if all(row.get(k) == v for k, v in want.items()):
            for f in field_names:
                if isinstance(row.get(f), (int, float)):
                    return float(row[f])
    return None


def _busy(res: Results) -> float | None:
    """The highest 1-minute load average of the run, if it was above half the cores."""
    m = res.machine
    busiest = max(m.load_start[0], m.load_end[0] if m.load_end else 0.0)
    return busiest if busiest > m.cores / 2 else None


def _not_met(res: Results, detail: str = "") -> str:
    """A missed target, said to be inconclusive when the machine was busy (its figures are upper bounds)."""
    notes = [detail] if detail else []
    if _busy(res) is not None:
        notes.append("on a busy machine, so not conclusive")
    return "**not met**" + (f" ({'; '.join(notes)})" if notes else "")


def _cpu_note(res: Results, stats: Stats) -> list[str]:
    """On a busy machine, the calling thread's CPU time beside the wall time."""
    if _busy(res) is None or stats.cpu_median is None:
        return []
    return [f"CPU time of the calling thread {stats.cpu_median * 1e6:.2f} µs"]


def _evaluate_target(res: Results) -> list[str]:
    lines = []
    jit = {r: t["rewardc_jit"] for r, t in res.table.items() if "rewardc_jit" in t}
    kernel = {r: _rust_stats(res, r).get("rust_jit", {}) for r in jit}
    for n, limit in ((1, 1.0), (256, 1.5)):
        figures = {r: by_n[n].median * 1e6 for r, by_n in jit.items() if n in by_n}
        if not figures:
            lines.append(f"- `Reward.evaluate` ≤ {limit} µs at N = {n}: not measured in this run.")
            continue
        met = [r for r, us in figures.items() if us <= limit]
        verdict = "**met**" if len(met) == len(figures) else _not_met(res, f"{len(met)} of {len(figures)} rewards")
        parts = []
        for r, us in figures.items():
            k = kernel[r].get(n)
            notes = [f"kernel from Rust {k.median * 1e6:.3f} µs"] if k else []
            notes += _cpu_note(res, jit[r][n])
            parts.append(f"{r} {us:.2f} µs" + (f" ({'; '.join(notes)})" if notes else ""))
        lines.append(f"- `Reward.evaluate` ≤ {limit} µs at N = {n}: {verdict}: " + "; ".join(parts) + ".")
    into_stats = {r: t["rewardc_into"][256] for r, t in res.table.items() if 256 in t.get("rewardc_into", {})}
    into = {r: s.median * 1e6 for r, s in into_stats.items()}
    if into:
        met = [r for r, us in into.items() if us <= 0.8]
        verdict = "**met**" if len(met) == len(into) else _not_met(res, f"{len(met)} of {len(into)} rewards")
        figures_text = "; ".join(
            f"{r} {us:.2f} µs" + "".join(f" ({note})" for note in _cpu_note(res, into_stats[r]))
            for r, us in into.items()
        )
        lines.append(f"- `evaluate_into` (the `out=` form) ≤ 0.8 µs at N = 256: {verdict}: {figures_text}.")
    else:
        why = res.failures.get("rewardc_into", "not measured in this run")
        lines.append(f"- `evaluate_into` (the `out=` form) ≤ 0.8 µs at N = 256: {why}.")
    return lines


def _her_ratios(res: Results) -> dict[int, float]:
    """``RewardHerReplayBuffer`` time over SB3's sparse ``HerReplayBuffer`` time, by batch size."""
    rows = records(res.her)
    ratios = {}
    for batch in sorted({int(r["batch"]) for r in rows if "batch" in r}):
        ours = _find(rows, {"buffer": "rewardc", "batch": batch}, ("median_ms",))
        sparse = _find(rows, {"buffer": "sb3-sparse", "batch": batch}, ("median_ms",))
        if ours is not None and sparse:
            ratios[batch] = ours / sparse
    return ratios


def _her_target(res: Results) -> str:
    head = "- HER sampling, `RewardHerReplayBuffer` / SB3's sparse `HerReplayBuffer` ≤ 1.0 at batch 256 and 2048"
    ratios = _her_ratios(res)
    if not ratios:
        return f"{head}: {res.missing.get('her', 'not measured in this run')}."
    absent = [b for b in (256, 2048) if b not in ratios]
    if absent:
        verdict = f"not measured at batch {', '.join(map(str, absent))} in this run"
    else:
        verdict = "**met**" if all(r <= 1.0 for r in ratios.values()) else _not_met(res)
    figures = "; ".join(f"{r:.2f} at batch {b}" for b, r in ratios.items())
    return f"{head}: {verdict}: {figures} (ms per `sample` in the table below)."


def _her_table(res: Results) -> list[str]:
    rows = records(res.her)
    if not rows or not all("median_ms" in r for r in rows):
        return _records_table(rows)
    base = {int(r["batch"]): r["median_ms"] for r in rows if r.get("buffer") == "sb3-sparse"}
    lines = [
        "| batch | buffer | ms per `sample` (median) | runs, min-max | x SB3 sparse |",
        "|---:|---|---:|---:|---:|",
    ]
    for r in sorted(rows, key=lambda r: int(r["batch"])):
        runs = r.get("runs_ms") or (r["median_ms"],)
        ratio = f"{r['median_ms'] / base[int(r['batch'])]:.2f}" if int(r["batch"]) in base else ""
        lines.append(
            f"| {r['batch']} | {r['buffer']} | {r['median_ms']:.3f} | {min(runs):.3f}-{max(runs):.3f} | {ratio} |"
        )
    return lines


def _vector_target(res: Results) -> str:
    head = "- Vector environments: overhead per vector step ≤ 2 µs + kernel at 16 envs"
    rows = records(res.vector)
    row = rows[0] if rows else {}
    wrapper, overhead, kernel = row.get("wrapper_us"), row.get("overhead_us"), row.get("evaluate_us")
    if not isinstance(wrapper, float) or not isinstance(overhead, float) or not isinstance(kernel, float):
        return f"{head}: {res.missing.get('vector', 'not measured in this run')}."
    envs = int(row.get("num_envs", 0))
    if envs != 16:
        verdict = f"not measured at 16 envs in this run ({envs})"
    else:
        limit = "the numpy calls and info writes of a step at Python's cost per call; see python.md"
        verdict = "**met**" if wrapper <= 2.0 else _not_met(res, limit)
    plain = row.get("unwrapped_steps_per_s")
    step = f"; the unwrapped step itself takes {1e3 / plain:.2f} ms" if isinstance(plain, float) and plain > 0 else ""
    return (
        f"{head}: {verdict}: the wrapper costs {overhead:.1f} µs per vector step (as `bench_vector` measures "
        f"it), of which `evaluate` {kernel:.1f} µs, leaving {wrapper:.1f} µs ({envs} envs{step})."
    )


def _threads_target(res: Results) -> str:
    head = f"- N = 10^6 with threads ≤ 0.65x the single-thread time (`{THREADS_ENV}`, `rewardc bench`)"
    single = res.threads.get("1")
    multi = res.threads.get(str(res.machine.cores))
    if not single or not multi:
        return f"{head}: {res.missing.get('threads', 'not measured in this run')}."
    if res.thread_ratios:
        # Threaded and single-thread timed in turn in each process: the ratio per process is the figure.
        ratios = res.thread_ratios
        ratio = statistics.median(ratios)
        how = (
            f"median over {len(ratios)} processes of `jit-threads` / `jit` timed in turn in each, "
            f"{min(ratios):.2f}-{max(ratios):.2f}x; across processes "
        )
    else:
        ratio = statistics.median(multi) / statistics.median(single)
        how = ""
    verdict = "**met**" if ratio <= 0.65 else _not_met(res)
    return (
        f"{head}: {verdict}: {ratio:.2f}x ({how}{statistics.median(multi):.2f} against "
        f"{statistics.median(single):.2f} ns/transition, medians of {len(multi)} alternating processes each)."
    )


def _unimodal_target(res: Results) -> str:
    head = "- JIT at N = 256 ≤ 2.1 ns/transition in at least 9 of 10 fresh processes (`axes_priority`)"
    if not res.unimodal:
        return f"{head}: {res.missing.get('rust', 'not measured in this run')}."
    good = sum(1 for x in res.unimodal if x <= 2.1)
    if len(res.unimodal) < 10:
        verdict = f"not measured: only {len(res.unimodal)} processes in this run"
    else:
        verdict = "**met**" if good >= 9 else _not_met(res)
    figures = ", ".join(f"{x:.2f}" for x in sorted(res.unimodal))
    return f"{head}: {verdict}: {good} of {len(res.unimodal)} (sorted, ns: {figures})."


def _machine(res: Results) -> list[str]:
    m = res.machine
    mem = f", {m.memory_gib:.0f} GiB" if m.memory_gib else ""
    end = "" if m.load_end is None else " / ".join(f"{x:.2f}" for x in m.load_end)
    start = " / ".join(f"{x:.2f}" for x in m.load_start)
    versions = ", ".join(f"{k} {v}" for k, v in m.versions.items())
    busiest = _busy(res)
    busy = (
        [
            f"- **Measured on a busy machine** (1-minute load average up to {busiest:.1f} on {m.cores} cores): "
            "other work shared the cores, so the figures are noisy upper bounds, not idle-machine figures."
        ]
        if busiest is not None
        else []
    )
    return [
        *busy,
        f"- Machine: {m.cpu}, {m.cores} cores{mem}; Python {m.python}; {versions}.",
        f"- Load average (1 / 5 / 15 min): {start} at the start, {end} at the end.",
        f"- Run: {m.started}, commit `{m.commit}`, {m.seconds:.0f} s"
        + (" (`--quick`: small batches and few samples, not figures to quote)" if res.quick else "")
        + ".",
    ]


def _method(res: Results) -> list[str]:
    lines = [
        f"Each cell is the median time of one call in µs, with the interquartile range, over {res.rounds} "
        f"samples; a sample times as many calls as take about {res.target_s * 1e3:.0f} ms, and the contenders "
        "take their samples in turns (rotating order) so that a change of load falls on all alike. "
        f"From N = {_n(FRESH_FROM_N)} on, calls cycle through fresh input sets spanning "
        f"{FRESH_POOL_BYTES >> 20} MiB, so no call finds its inputs in the caches. "
        f"Before anything is timed, every contender's total, terms and success were checked against "
        "rewardc's JIT at every batch size (relative tolerance 1e-12; the interpreter bit for bit; the object "
        "is put near the goal in half the rows, so both success and failure occur). "
        "Each contender computes what `evaluate` returns: the total, each term and the success flags "
        "(Gymnasium-Robotics' `compute_reward` only the total).",
        "",
        "Every contender runs on one thread (`torch.set_num_threads(1)`, XLA's multi-threaded Eigen off; "
        "numpy and numba use one anyway)"
        + (
            f", except rewardc's `evaluate`, which runs with its default threads (`{THREADS_ENV}` unset). "
            if res.extension_threads
            else ", rewardc's `evaluate` too (the extension has no thread knob). "
        )
        + "JAX gets its inputs as device arrays made once, and each call waits for the result "
        "(`block_until_ready`); PyTorch reads the numpy arrays without a copy (`torch.from_numpy`). "
        "The rows from Rust come from `rewardc bench "
        "--format json` in separate processes (median and quartiles over the processes; its own inputs, "
        "its memory floor reads the same buffers each time, so below N = 10^6 it is in cache). "
        "The numpy memory floor is the time to sum the reward's input arrays once; at small N it is "
        "numpy's call overhead, not a floor.",
    ]
    return lines


def _setup() -> tuple[str, str, str]:
    """The HER benchmark's reward, and the vector benchmark's environment and reward."""
    from . import HER_REWARD, VECTOR_ENV, VECTOR_REWARD

    return HER_REWARD, VECTOR_ENV, VECTOR_REWARD


def render(res: Results, plot_name: str | None, json_name: str | None = None) -> str:
    """The generated section, markers included."""
    from . import BEGIN, END

    lines = [
        BEGIN,
        "## Side by side from Python: `python -m rewardc.bench`",
        "",
        "Generated by `make bench-python` (`.venv/bin/python -m rewardc.bench`); "
        "everything up to the end marker is rewritten by the next run"
        + (f"; every sample is in [`{json_name}`]({json_name})." if json_name else "."),
        "",
        *_machine(res),
        "",
        "### Targets (issue 12)",
        "",
        *_evaluate_target(res),
        _her_target(res),
        _vector_target(res),
        _threads_target(res),
        _unimodal_target(res),
        "",
    ]
    if res.table:
        lines += ["### Time per call, µs (median, interquartile range)", "", *_method(res), ""]
        if plot_name:
            lines += [f"![time per call against N, log-log, every contender]({plot_name})", ""]
        for reward in res.table:
            lines += [f"#### `rewards/paper/{reward}.reward`", "", *_table(res, reward), ""]
        lines += [
            "### Compile times",
            "",
            "First calls include tracing and compiling; JAX and `torch.compile` compile again for each new "
            "batch shape (the last columns add up those first calls; the first `torch.compile` of the process "
            "also pays its own start-up). None of it is in the tables above.",
            "",
            *_compile_table(res),
            "",
        ]
    elif res.rust:
        for reward in res.rust:
            lines += [f"#### `rewards/paper/{reward}.reward`", "", *_table(res, reward), ""]
    if res.unimodal:
        lines += [
            f"### The JIT at N = 256 in {len(res.unimodal)} fresh processes",
            "",
            "`rewardc bench rewards/paper/axes_priority.reward --n 256`, one process each, ns/transition in "
            "the order they ran: " + ", ".join(f"{x:.3f}" for x in res.unimodal) + ".",
            "",
        ]
    if res.threads:
        lines += [f"### N = 10^6 by `{THREADS_ENV}` (ns/transition, one process each)", ""]
        lines += [f"- `{THREADS_ENV}={k}`: " + ", ".join(f"{x:.3f}" for x in v) for k, v in res.threads.items()]
        lines.append("")
    if res.evaluate:
        lines += [
            f"### `evaluate` and `evaluate_into`, by `{res.sources.get('evaluate', 'bench_evaluate')}`",
            "",
            "Its own method (the issue's): medians of runs of thousands of calls on one batch, µs per call.",
            "",
            *_records_table(records(res.evaluate)),
            "",
        ]
    her_reward, vector_env, vector_reward = _setup()
    her_by = res.sources.get("her", "bench_her")
    lines += [f"### HER sampling (`{her_by}`, `{her_reward}`, FetchReach-v4 transitions)", ""]
    lines += _her_table(res) or [res.missing.get("her", "not measured in this run") + "."]
    vector_by = res.sources.get("vector", "bench_vector")
    lines += [
        "",
        f"### Vector environments: {vector_env}, `{vector_reward}`, steps/s wrapped and unwrapped (`{vector_by}`)",
        "",
    ]
    lines += _records_table(records(res.vector)) or [res.missing.get("vector", "not measured in this run") + "."]
    lines.append("")
    gaps = dict(res.failures)
    gaps.update({k: v for k, v in res.missing.items() if k not in ("her", "vector")})
    if gaps:
        lines += ["### Not measured", ""]
        lines += [f"- {res.labels.get(k) or LABELS.get(k, k)}: {v}" for k, v in gaps.items()]
        lines.append("")
    lines.append(END)
    return "\n".join(lines) + "\n"


def _plot(res: Results, path: Path) -> None:
    rewards = list(res.table) or list(res.rust)
    if not rewards:
        return
    panels = {reward: _rows(res, reward) for reward in rewards}
    log_log_panels(
        panels,
        res.sizes,
        lambda key: STYLES.get(key, ("gray", "-", 1.2)),
        lambda key: _label(res, key),
        path,
        ncol=3,
        metadata={"Date": None},
    )


def log_log_panels(
    panels: dict[str, dict[str, dict[int, Stats]]],
    sizes: Sequence[int],
    style: Callable[[str], tuple[str, str, float]],
    label: Callable[[str], str],
    path: Path,
    *,
    ncol: int,
    title: str | None = None,
    **savefig: Any,
) -> None:
    """Median time per call against N, log-log, one panel per entry of ``panels`` (title -> key
    -> n -> stats), with one legend for all; ``style(key)`` is ``(colour, line style, width)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    matplotlib.rcParams["svg.hashsalt"] = "rewardc.bench"
    matplotlib.rcParams["svg.fonttype"] = "none"
    cols = 2 if len(panels) > 1 else 1
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols, 4.6 * rows), squeeze=False, sharex=True)
    for ax, (name, by_key) in zip(axes.flat, panels.items(), strict=False):
        for key, by_n in by_key.items():
            ns = [n for n in sizes if n in by_n]
            color, line, width = style(key)
            ax.plot(
                ns,
                [by_n[n].median for n in ns],
                line,
                marker="o",
                markersize=3,
                color=color,
                linewidth=width,
                label=label(key).replace("`", ""),
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(name)
        ax.set_xlabel("N (transitions per call)")
        ax.set_ylabel("time per call (s)")
        ax.grid(True, which="major", alpha=0.3)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    legend: dict[str, Any] = {}
    for ax in axes.flat:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(text, handle)
    fig.legend(list(legend.values()), list(legend), loc="lower center", ncol=ncol, fontsize="small", frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.12 if rows > 1 else 0.25, 1, 0.97 if title else 1))
    fig.savefig(path, **savefig)
    plt.close(fig)


def to_json(res: Results) -> dict[str, Any]:
    """Everything the run measured, every sample included, as plain JSON data."""

    def stats(by_key: dict[str, dict[int, Stats]]) -> dict[str, Any]:
        return {k: {str(n): dataclasses.asdict(s) for n, s in by_n.items()} for k, by_n in by_key.items()}

    return {
        "machine": dataclasses.asdict(res.machine),
        "sizes": list(res.sizes),
        "quick": res.quick,
        "rounds": res.rounds,
        "target_s": res.target_s,
        "seconds_per_call": {reward: stats(by_key) for reward, by_key in res.table.items()},
        "first_call_s": {
            r: {k: {str(n): t for n, t in v.items()} for k, v in f.items()} for r, f in res.first_calls.items()
        },
        "load_s": res.load_s,
        "rust_ns_per_transition": {
            reward: [
                {
                    "compile_ms": run.compile_ms,
                    "runs": [{"backend": b, "n": n, "ns": v} for (b, n), v in run.ns.items()],
                }
                for run in runs
            ]
            for reward, runs in res.rust.items()
        },
        "unimodal_ns": res.unimodal,
        "threads_ns": res.threads,
        "thread_ratios": res.thread_ratios,
        "evaluate": records(res.evaluate),
        "her": records(res.her),
        "vector": records(res.vector),
        "not_measured": {**res.failures, **res.missing},
    }


def write_report(res: Results, out: Path, plot: Path, raw: Path | None = None) -> None:
    """Writes the plot (and ``raw``, the measurements as JSON) and replaces the generated section
    of ``out`` (appending it the first time)."""
    from . import BEGIN, END

    made_plot = bool(res.table or res.rust)
    if made_plot:
        plot.parent.mkdir(parents=True, exist_ok=True)
        _plot(res, plot)
    link = os.path.relpath(plot, out.parent) if made_plot else None
    if raw is not None:
        raw.write_text(json.dumps(to_json(res), indent=1) + "\n")
    section = render(res, link, None if raw is None else os.path.relpath(raw, out.parent))
    replace_section(out, BEGIN, END, section)


def replace_section(out: Path, begin_marker: str, end_marker: str, section: str) -> None:
    """Replaces the part of ``out`` from ``begin_marker`` to ``end_marker`` with ``section`` (which
    carries both), keeping the rest of the file; appends it when the file has neither marker."""
    text = out.read_text() if out.exists() else ""
    begin, end = text.find(begin_marker), text.find(end_marker)
    if begin >= 0 and end > begin:
        rest = text[end + len(end_marker) :].lstrip("\n")
        text = text[:begin] + section + ("\n" + rest if rest else "")
    elif begin >= 0 or end >= 0:
        raise SystemExit(
            f"rewardc.bench: {out} has only one of the markers `{begin_marker}` / `{end_marker}`: fix it by hand"
        )
    else:
        text = (text.rstrip("\n") + "\n\n" if text else "") + section
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(out)
