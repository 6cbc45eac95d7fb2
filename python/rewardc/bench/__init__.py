"""``python -m rewardc.bench``: rewardc side by side with numpy, numba, JAX and PyTorch.

In one process, for each of the paper's four rewards and each batch size N
in {1, 16, 256, 4096, 65536, 10^6}, the suite times: Gymnasium-Robotics'
own ``compute_reward`` (vanilla), a hand-written numpy version, numba
``@njit``, JAX ``jit`` on CPU, PyTorch eager and ``torch.compile``,
rewardc's interpreter and JIT through Python (``evaluate``, and
``evaluate_into`` where the facade has it), and a memory floor (numpy
summing the same input bytes). Every contender's values are checked
against rewardc's before anything is timed. The JIT is also measured from
Rust (``rewardc bench`` in fresh processes), and the suite runs the HER
sampling and vector-environment benchmarks where they exist.

It writes its section of ``docs/performance.md`` (between
:data:`BEGIN` and :data:`END`, keeping the rest of the file) and a log-log
plot beside it. The ``backends`` section (:mod:`rewardc.bench.backends`:
rewardc's JAX and PyTorch code against hand-written code, and the CPU JIT)
has markers of its own, so each part is rewritten only by a run of it. ``--quick`` runs a small version (for a test);
``--sections`` picks sections. numba, JAX and PyTorch are imported only
here, when the suite runs (``python/requirements-bench.txt``).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import inspect
import os
import statistics
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rewardc.reward import load

from ._contenders import Contender, build_contenders, first_call
from ._harness import Machine, Pool, Stats, make_pool, time_interleaved
from ._kernels import SHAPES, shape_of
from ._rust import THREADS_ENV, RustRun, rust_bench, threads_knob

__all__ = ["BEGIN", "END", "MAIN_SECTIONS", "SECTIONS", "SIZES", "Results", "main", "run"]

#: The markers around the generated part of the output file.
BEGIN = "<!-- BEGIN rewardc.bench -->"
END = "<!-- END rewardc.bench -->"
#: The batch sizes of the full run (``--quick``: the first three).
SIZES: tuple[int, ...] = (1, 16, 256, 4096, 65_536, 1_000_000)
QUICK_SIZES: tuple[int, ...] = (1, 16, 256)
#: What ``--sections`` can select.
SECTIONS: tuple[str, ...] = ("contenders", "evaluate", "rust", "her", "vector", "backends")
#: The sections whose figures go between :data:`BEGIN` and :data:`END` (``backends`` has its own markers).
MAIN_SECTIONS: tuple[str, ...] = SECTIONS[:-1]
PAPER: tuple[str, ...] = ("vanilla", "z_priority", "axes_priority", "manhattan")
#: Fresh processes for the N = 256 spread of the JIT (the issue-12 target: 9 of 10 at most 2.1 ns).
UNIMODAL_PROCESSES = 10
UNIMODAL_REWARD = "axes_priority"
THREADS_N = 1_000_000
THREADS_PAIRS = 3
RUST_PROCESSES = 3
#: The HER sampling benchmark's reward (it collects FetchReach-v4 transitions).
HER_REWARD = "axes_priority"
#: The vector-environment benchmark: 16 copies of this environment, wrapped with this reward.
VECTOR_ENV = "FetchPickAndPlace-v4"
VECTOR_REWARD = "axes_priority"
#: Vector steps per timed run (each is 16 MuJoCo steps, ~0.5-3 ms each on this machine).
VECTOR_STEPS = 100


@dataclass
class Results:
    """Everything one run measured; the report is made from it alone."""

    machine: Machine
    sizes: tuple[int, ...]
    quick: bool
    sections: tuple[str, ...]
    rounds: int = 0
    target_s: float = 0.0
    labels: dict[str, str] = field(default_factory=dict)
    #: reward -> contender key -> n -> seconds per call
    table: dict[str, dict[str, dict[int, Stats]]] = field(default_factory=dict)
    #: reward -> contender key -> n -> first-call seconds (compiles), for the compiling contenders
    first_calls: dict[str, dict[str, dict[int, float]]] = field(default_factory=dict)
    #: reward -> seconds for ``rewardc.load`` (parse, check, lower, JIT), median of 5
    load_s: dict[str, float] = field(default_factory=dict)
    #: contender key -> why it is missing
    failures: dict[str, str] = field(default_factory=dict)
    #: Whether the extension reads THREADS_ENV (then rewardc's `evaluate` may split large batches).
    extension_threads: bool = False
    #: reward -> one RustRun per process
    rust: dict[str, list[RustRun]] = field(default_factory=dict)
    #: ns per transition of the JIT at N = 256 in each fresh process
    unimodal: list[float] = field(default_factory=list)
    #: THREADS_ENV value -> ns per transition at N = THREADS_N, one per process
    threads: dict[str, list[float]] = field(default_factory=dict)
    #: jit-threads over jit at N = THREADS_N within one process (a binary that times both in turn)
    thread_ratios: list[float] = field(default_factory=list)
    #: section -> the function that measured it (another module's benchmark)
    sources: dict[str, str] = field(default_factory=dict)
    #: section -> why it was not measured
    missing: dict[str, str] = field(default_factory=dict)
    evaluate: list[Any] = field(default_factory=list)
    her: Any = None
    vector: Any = None
    #: The backends section's own results (``rewardc.bench.backends``), when it ran.
    backends: Any = None


def _root() -> Path:
    here = Path(__file__).resolve()
    for parent in (Path.cwd(), *here.parents):
        if (parent / "rewards" / "paper" / "vanilla.reward").is_file():
            return parent
    raise SystemExit("rewardc.bench: run it from the repository (rewards/paper/ not found)")


def _versions(names: Sequence[str]) -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    found = {}
    for name in names:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


def _close(name: str, label: str, got: Any, want: Any, what: str) -> None:
    got = np.asarray(got, dtype=np.float64)
    want = np.asarray(want, dtype=np.float64)
    if got.shape != want.shape or not np.allclose(got, want, rtol=1e-12, atol=1e-12):
        bad = np.flatnonzero(~np.isclose(got.reshape(-1), want.reshape(-1), rtol=1e-12, atol=1e-12))
        raise AssertionError(
            f"{label} computes a different {what} for `{name}` than rewardc "
            f"(shapes {got.shape} / {want.shape}, first differing rows {bad[:5].tolist()})"
        )


def _verify(name: str, contenders: list[Contender], bound: dict[str, Any], reference: Any) -> None:
    """Checks every contender against rewardc's JIT on one input set: total, terms, success."""
    want_total, want_terms, want_success = reference
    for c in contenders:
        outputs = bound[c.key].outputs
        if outputs is None:
            continue
        total, terms, success = outputs(0)
        _close(name, c.label, total, want_total, "total")
        if c.total_only:
            continue
        if len(terms) != len(want_terms):
            raise AssertionError(f"{c.label} returns {len(terms)} terms for `{name}`, rewardc {len(want_terms)}")
        for k, (t, w) in enumerate(zip(terms, want_terms, strict=True)):
            _close(name, c.label, t, w, f"term {k}")
        if not np.array_equal(np.asarray(success, dtype=bool), np.asarray(want_success, dtype=bool)):
            raise AssertionError(f"{c.label} computes a different success for `{name}` than rewardc")


def _measure_contenders(res: Results, root: Path, rewards: Sequence[str], pools: dict[int, Pool]) -> None:
    torch_compile = not res.quick
    if res.quick:
        res.failures["torch_compile"] = "not measured: `--quick` (compiling takes tens of seconds)"
    for name in rewards:
        path = root / "rewards" / "paper" / f"{name}.reward"
        compiled = {backend: load(path, backend=backend) for backend in ("jit", "interp")}
        loads = []
        for _ in range(5):
            start = time.perf_counter()
            load(path, backend="jit")
            loads.append(time.perf_counter() - start)
        res.load_s[name] = statistics.median(loads)
        shape = shape_of(name)
        contenders = build_contenders(name, shape, compiled, torch_compile=torch_compile, failures=res.failures)
        table = res.table.setdefault(name, {})
        firsts = res.first_calls.setdefault(name, {})
        for n in res.sizes:
            pool = pools[n]
            bound = {}
            for c in list(contenders):
                res.labels[c.key] = c.label
                try:
                    b = c.bind(pool)
                    firsts.setdefault(c.key, {})[n] = first_call(b)
                except Exception as e:  # torch.compile compiles at the first call and may fail there
                    if c.key != "torch_compile":
                        raise
                    res.failures[c.key] = f"does not work here: {type(e).__name__}: {str(e).strip().splitlines()[0]}"
                    contenders.remove(c)
                    continue
                bound[c.key] = b
            # Checked at every batch size: the one-row and the threaded paths too.
            first_set = {i.name: pool.sets[0][i.name] for i in compiled["jit"].inputs}
            ev = compiled["jit"].evaluate(**first_set)
            reference = (ev.total, tuple(ev.terms.values()), ev.success)
            # A contender that computes something else is left out (and said so), not timed.
            for c in list(contenders):
                try:
                    _verify(name, [c], bound, reference)
                except AssertionError as e:
                    res.failures[c.key] = f"**left out: {e} at N = {n}**"
                    contenders.remove(c)
                    del bound[c.key]
            if not np.array_equal(compiled["interp"].evaluate(**first_set).total, ev.total):
                res.failures["rewardc_interp"] = f"**rewardc's interpreter and JIT disagree on `{name}` at N = {n}**"
            stats = time_interleaved({key: b.call for key, b in bound.items()}, rounds=res.rounds, target=res.target_s)
            for key, s in stats.items():
                table.setdefault(key, {})[n] = s
            print(
                f"  {name:<14} N={n:<8} "
                + " ".join(f"{k}={s.median * 1e6:.2f}" for k, s in stats.items())
                + " (µs/call)",
                flush=True,
            )
        # Keep the first calls only where they include a compile.
        for key in list(firsts):
            if key not in ("numba", "jax", "torch_compile"):
                del firsts[key]
    from rewardc.reward import extension_path

    res.extension_threads = threads_knob(extension_path()) and THREADS_ENV not in os.environ


def _measure_rust(res: Results, root: Path, rewards: Sequence[str], binary: Path) -> None:
    if not binary.is_file():
        res.missing["rust"] = f"not measured: `{binary}` is not built (`cargo build --release -p rewardc`)"
        return
    processes = 1 if res.quick else RUST_PROCESSES
    for name in rewards:
        path = root / "rewards" / "paper" / f"{name}.reward"
        res.rust[name] = [rust_bench(binary, path, res.sizes) for _ in range(processes)]
        print(f"  rust {name}: " + ", ".join(f"{r.ns[('jit', 256)]:.3f}" for r in res.rust[name]) + " ns @256")
    if UNIMODAL_REWARD in rewards:
        path = root / "rewards" / "paper" / f"{UNIMODAL_REWARD}.reward"
        count = 2 if res.quick else UNIMODAL_PROCESSES
        res.unimodal = [rust_bench(binary, path, [256]).ns[("jit", 256)] for _ in range(count)]
        print("  rust N=256 in fresh processes: " + ", ".join(f"{x:.3f}" for x in res.unimodal))
        if res.quick:
            res.missing["threads"] = "not measured: `--quick`"
        elif not threads_knob(binary):
            res.missing["threads"] = f"not measured: the binary has no thread knob (it does not read `{THREADS_ENV}`)"
        else:
            threaded = str(res.machine.cores)
            threaded_runs = []
            for _ in range(THREADS_PAIRS):
                for value in ("1", threaded):
                    run = rust_bench(binary, path, [THREADS_N], env={THREADS_ENV: value})
                    if value == threaded:
                        threaded_runs.append(run)
                    # A binary that times both in one run reports the threaded one as `jit-threads`.
                    key = ("jit-threads", THREADS_N) if ("jit-threads", THREADS_N) in run.ns else ("jit", THREADS_N)
                    res.threads.setdefault(value, []).append(run.ns[key])
            print(f"  rust N={THREADS_N} by {THREADS_ENV}: {res.threads}")
            # Pairs timed in turn in one process (main runs and the threaded ones), where the binary has them.
            runs = [*res.rust.get(UNIMODAL_REWARD, []), *threaded_runs]
            res.thread_ratios = [
                r.ns[("jit-threads", THREADS_N)] / r.ns[("jit", THREADS_N)]
                for r in runs
                if ("jit-threads", THREADS_N) in r.ns and ("jit", THREADS_N) in r.ns
            ]


def _optional(modules: Sequence[str], functions: Sequence[str]) -> Callable[..., Any] | None:
    """The first of ``functions`` found in the first of ``modules`` that exists, else None."""
    for module in modules:
        if importlib.util.find_spec(module) is None:
            continue
        imported = importlib.import_module(module)
        for fn in functions:
            found = getattr(imported, fn, None)
            if callable(found):
                return found  # type: ignore[no-any-return]
    return None


def _accepted(fn: Callable[..., Any], kwargs: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of ``kwargs`` that ``fn`` takes (another engineer's function may change)."""
    params = inspect.signature(fn).parameters
    return {k: v for k, v in kwargs.items() if k in params}


def _section(res: Results, key: str, modules: Sequence[str], function: str, *args: Any, **kwargs: Any) -> Any:
    """Runs ``function(*args, **kwargs)`` from the first of ``modules`` that has it; records why not otherwise."""
    where = " or ".join(f"`{m}`" for m in modules)
    try:
        fn = _optional(modules, [function])
        if fn is None:
            res.missing[key] = f"not measured: no `{function}` in {where} yet"
            return None
        res.sources[key] = f"{fn.__module__}.{fn.__name__}"
        return fn(*args, **_accepted(fn, kwargs))
    except Exception as e:
        res.missing[key] = f"not measured: `{function}` from {where} failed: {type(e).__name__}: {e}"
        traceback.print_exc()
        return None


def _measure_her(res: Results, root: Path) -> None:
    path = root / "rewards" / "paper" / f"{HER_REWARD}.reward"
    if res.quick:
        kwargs: dict[str, Any] = dict(batches=(256,), steps=300, runs=2, calls=3)
    else:
        kwargs = dict(batches=(256, 2048), steps=10_000, runs=7, calls=200)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res.her = _section(res, "her", ["rewardc.bench.her"], "bench_her", path, **kwargs)


def _measure_vector(res: Results, root: Path) -> None:
    import gymnasium as gym

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)
    reward = load(root / "rewards" / "paper" / f"{VECTOR_REWARD}.reward")

    def make_env() -> Any:
        return gym.make(VECTOR_ENV)

    if res.quick:
        kwargs: dict[str, Any] = dict(num_envs=2, steps=5, repeats=2)
    else:
        kwargs = dict(num_envs=16, steps=VECTOR_STEPS, repeats=7)
    res.vector = _section(res, "vector", ["rewardc.bench.vector"], "bench_vector", make_env, reward, **kwargs)


def _measure_evaluate(res: Results, root: Path, rewards: Sequence[str]) -> None:
    paths = [root / "rewards" / "paper" / f"{name}.reward" for name in rewards]
    kwargs: dict[str, Any] = dict(sizes=(1, 256), runs=3, calls=200) if res.quick else dict(sizes=(1, 256))
    found = _section(res, "evaluate", ["rewardc.bench.evaluate"], "bench_evaluate", paths, **kwargs)
    res.evaluate = [] if found is None else list(found)


def run(
    *,
    sections: Sequence[str] = SECTIONS,
    quick: bool = False,
    rewards: Sequence[str] = PAPER,
    binary: Path | None = None,
    root: Path | None = None,
    device: str = "cpu",
    dtype: str = "float64",
    backend_rewards: Sequence[str] | None = None,
) -> Results:
    """Measures the selected sections and returns the results (see the module doc); ``device``,
    ``dtype`` and ``backend_rewards`` (default: all of them) are the backends section's."""
    base = _root() if root is None else root
    bin_path = base / "target" / "release" / "rewardc" if binary is None else binary
    start = time.perf_counter()
    res = Results(
        machine=Machine.now(base),
        sizes=QUICK_SIZES if quick else SIZES,
        quick=quick,
        sections=tuple(sections),
        rounds=3 if quick else 11,
        target_s=0.002 if quick else 0.02,
    )
    print(f"rewardc.bench: {res.machine.cpu}, {res.machine.cores} cores, load {res.machine.load_start}", flush=True)
    if "contenders" in sections:
        names = ("grip", "achieved", "goal")
        lo, hi = np.array([1.0, 0.3, 0.35]), np.array([1.6, 1.2, 0.9])
        pools = {n: make_pool(n, names, lo, hi, seed=n) for n in res.sizes}
        _measure_contenders(res, base, rewards, pools)
        del pools
    if "evaluate" in sections:
        _measure_evaluate(res, base, rewards)
    if "rust" in sections:
        _measure_rust(res, base, rewards, bin_path)
    if "her" in sections:
        _measure_her(res, base)
    if "vector" in sections:
        _measure_vector(res, base)
    if "backends" in sections:
        from .backends import run_backends

        res.backends = run_backends(base, quick=quick, device=device, dtype=dtype, rewards=backend_rewards)
    res.machine.versions = _versions(["numpy", "numba", "jax", "jaxlib", "torch", "gymnasium-robotics"])
    res.machine.finish(time.perf_counter() - start)
    return res


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m rewardc.bench", description=(__doc__ or "").split("\n\n", 1)[0].split(": ", 1)[-1]
    )
    parser.add_argument(
        "--sections",
        default=",".join(SECTIONS),
        help=f"comma-separated sections to run (default: all of {','.join(SECTIONS)})",
    )
    parser.add_argument("--quick", action="store_true", help="small batches, few samples: checks the suite runs")
    parser.add_argument("--rewards", default=",".join(PAPER), help="comma-separated paper rewards (default: all four)")
    parser.add_argument(
        "--out", type=Path, default=None, help="the Markdown file to write (default: docs/performance.md)"
    )
    parser.add_argument("--plot", type=Path, default=None, help="the plot (default: OUT's stem + `-python.svg`)")
    parser.add_argument("--rewardc-bin", type=Path, default=None, help="the CLI (default: target/release/rewardc)")
    parser.add_argument("--json", type=Path, default=None, help="also write every measurement (each sample) as JSON")
    parser.add_argument(
        "--device", choices=("cpu", "cuda"), default="cpu", help="the backends section's JAX and torch device"
    )
    parser.add_argument(
        "--dtype", choices=("float64", "float32"), default="float64", help="the backends section's input dtype"
    )
    parser.add_argument(
        "--backend-rewards",
        default=None,
        help="comma-separated rewards of the backends section (default: all six)",
    )
    parser.add_argument(
        "--backends-plot", type=Path, default=None, help="the backends plot (default: OUT's stem + `-backends.png`)"
    )
    args = parser.parse_args(argv)
    args.sections = [s for s in args.sections.split(",") if s]
    for s in args.sections:
        if s not in SECTIONS:
            parser.error(f"unknown section `{s}`: the sections are {', '.join(SECTIONS)}")
    from ._references import REFERENCES

    if args.backend_rewards is not None:
        args.backend_rewards = [r for r in args.backend_rewards.split(",") if r]
        for r in args.backend_rewards:
            if r not in REFERENCES:
                parser.error(f"unknown backends reward `{r}`: the section knows {', '.join(REFERENCES)}")
    args.rewards = [r for r in args.rewards.split(",") if r]
    for r in args.rewards:
        if r not in SHAPES:
            parser.error(f"unknown reward `{r}`: the suite knows {', '.join(PAPER)}")
    return args


def _command(argv: Sequence[str] | None) -> str:
    """The command line of this run, as the report states it."""
    import shlex
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    return " ".join(["python -m rewardc.bench", *map(shlex.quote, args)])


def main(argv: Sequence[str] | None = None) -> None:
    """The command line: measure, then write the report section and the plot."""
    from ._report import write_report

    args = _parse(argv)
    root = _root()
    out = args.out if args.out is not None else root / "docs" / "performance.md"
    plot = args.plot if args.plot is not None else out.with_name(f"{out.stem}-python.svg")
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    res = run(
        sections=args.sections,
        quick=args.quick,
        rewards=args.rewards,
        binary=args.rewardc_bin,
        root=root,
        device=args.device,
        dtype=args.dtype,
        backend_rewards=args.backend_rewards,
    )
    written: list[Path] = []
    if any(s in MAIN_SECTIONS for s in args.sections):
        write_report(res, out, plot, args.json)
        written += [out, *(p for p in (plot, args.json) if p is not None and p.exists())]
    if res.backends is not None:
        from .backends import write_section

        backends_plot = args.backends_plot or out.with_name(f"{out.stem}-backends.png")
        write_section(res.backends, out, backends_plot, _command(argv))
        written += [out, backends_plot]
    print(
        f"rewardc.bench: wrote {', '.join(dict.fromkeys(map(str, written)))} in {res.machine.seconds:.0f} s", flush=True
    )
    left_out = {} if res.backends is None else res.backends.left_out
    if left_out:
        raise SystemExit("rewardc.bench: backends that compute other values: " + "; ".join(left_out.values()))
    wrong = {k: v for k, v in res.failures.items() if v.startswith("**")}
    if wrong:
        # The report is written (it says so too); the exit status tells a script.
        raise SystemExit("rewardc.bench: contenders that compute other values: " + "; ".join(wrong.values()))
