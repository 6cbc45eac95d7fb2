"""The Python API of rewardc against the real compiled extension.

Each paper reward is checked against an independent numpy implementation,
vanilla against Gymnasium-Robotics' own sparse reward, and the rest of the
API (errors, params, pickling, threads, the command line) end to end.
"""

from __future__ import annotations

import json
import pickle
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import rewardc
from rewardc import _native, cli

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "rewards" / "paper"
LO = np.array([1.0, 0.3, 0.35])
HI = np.array([1.6, 1.2, 0.9])


def batch(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Random Fetch-like transitions; half have the object near the goal so both outcomes occur."""
    rng = np.random.default_rng(seed)
    goal = rng.uniform(LO, HI, size=(n, 3))
    achieved = rng.uniform(LO, HI, size=(n, 3))
    near = rng.random(n) < 0.5
    achieved[near] = goal[near] + rng.normal(scale=0.03, size=(near.sum(), 3))
    grip = goal + rng.normal(scale=0.05, size=(n, 3))
    return {"grip": grip, "achieved": achieved, "goal": goal}


# Independent numpy implementations of the paper rewards (rewards/paper/*.reward).


def np_sparse(achieved, goal, threshold=0.05):
    d = np.linalg.norm(achieved - goal, axis=-1)
    return np.where(d < threshold, 0.0, -1.0), d < threshold


def np_weighted(grip, goal, weights):
    return -np.sum(np.asarray(weights) * np.abs(grip - goal), axis=-1)


def np_manhattan(grip, goal, penalties=(5.0, 2.5, 1.0), eps=0.01):
    return -np.sum(np.asarray(penalties) * ((np.abs(grip - goal) - eps) > 0), axis=-1)


def expected(name: str, b: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    sparse, success = np_sparse(b["achieved"], b["goal"])
    if name == "vanilla":
        return {"sparse": sparse}, success
    if name == "axes_priority":
        return {"sparse": sparse, "axes": np_weighted(b["grip"], b["goal"], (10, 5, 1))}, success
    if name == "z_priority":
        return {"sparse": sparse, "z_first": np_weighted(b["grip"], b["goal"], (1, 1, 10))}, success
    if name == "manhattan":
        return {"sparse": sparse, "manhattan": np_manhattan(b["grip"], b["goal"])}, success
    raise KeyError(name)


def inputs_of(reward: rewardc.Reward, b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {i.name: b[i.name] for i in reward.inputs}


@pytest.fixture(scope="module")
def axes() -> rewardc.Reward:
    return rewardc.load(PAPER / "axes_priority.reward")


@pytest.mark.parametrize("name", ["vanilla", "axes_priority", "z_priority", "manhattan"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_rewards_match_numpy(name: str, seed: int) -> None:
    reward = rewardc.load(PAPER / f"{name}.reward")
    assert reward.name == name
    b = batch(1000, seed)
    ev = reward.evaluate(**inputs_of(reward, b))
    terms, success = expected(name, b)
    assert list(ev.terms) == list(terms) == reward.term_names
    for t, want in terms.items():
        assert ev.terms[t].dtype == np.float64 and ev.terms[t].shape == (1000,)
        np.testing.assert_allclose(ev.terms[t], want, rtol=1e-12, atol=1e-12, err_msg=t)
    np.testing.assert_allclose(ev.total, sum(terms.values()), rtol=1e-12, atol=1e-12)
    assert ev.success is not None and ev.success.dtype == np.bool_
    np.testing.assert_array_equal(ev.success, success)
    assert 0 < success.sum() < 1000  # both outcomes were exercised


def test_vanilla_equals_gymnasium_robotics_sparse_reward() -> None:
    gym = pytest.importorskip("gymnasium")
    gymnasium_robotics = pytest.importorskip("gymnasium_robotics")
    gym.register_envs(gymnasium_robotics)
    env = gym.make("FetchPickAndPlace-v4")
    try:
        fetch = env.unwrapped
        reward = rewardc.load(PAPER / "vanilla.reward")
        for seed in range(5):
            b = batch(2000, seed)
            theirs = fetch.compute_reward(b["achieved"], b["goal"], {})
            assert theirs.dtype == np.float32 and theirs.shape == (2000,)
            ev = reward.evaluate(achieved=b["achieved"], goal=b["goal"])
            np.testing.assert_array_equal(ev.total, theirs.astype(np.float64))
            np.testing.assert_array_equal(ev.success, fetch._is_success(b["achieved"], b["goal"]).astype(bool))
            assert 0 < ev.success.sum() < 2000
        # A real transition, with the goals the environment produced.
        obs, _ = env.reset(seed=0)
        for _ in range(5):
            obs, r, _, _, info = env.step(env.action_space.sample())
            ev = reward.evaluate(achieved=obs["achieved_goal"], goal=obs["desired_goal"])
            assert ev.total.shape == (1,)
            assert ev.total[0] == float(r)
            assert bool(ev.success[0]) == bool(info["is_success"])
    finally:
        env.close()


def test_metadata(axes: rewardc.Reward) -> None:
    assert axes.name == "axes_priority"
    assert [(i.name, i.type) for i in axes.inputs] == [("grip", "vec3"), ("achieved", "vec3"), ("goal", "vec3")]
    grip, achieved, goal = axes.inputs
    assert str(grip.source) == "observation[0:3]" and (grip.source.start, grip.source.end) == (0, 3)
    assert not grip.source.is_goal
    assert achieved.source == rewardc.Source("achieved_goal") and achieved.source.is_goal
    assert str(goal.source) == "desired_goal"
    assert grip.range == ((1.0, 0.3, 0.35), (1.6, 1.2, 0.9))
    assert axes.term_names == ["sparse", "axes"]
    assert axes.has_success
    assert axes.params == {"threshold": 0.05, "weights": (10.0, 5.0, 1.0)}
    assert axes.param_types == {"threshold": "scalar", "weights": "vec3"}
    assert axes.backend == "jit"  # the default, held to the interpreter bit for bit
    assert json.loads(axes.ir)["name"] == "axes_priority"
    assert all(w["severity"] in ("warning", "note") and w["code"][0] == "W" for w in axes.warnings)
    text = repr(axes)
    assert "axes_priority" in text and "grip: vec3" in text and "weights=(10.0, 5.0, 1.0)" in text


def test_ir_round_trip(axes: rewardc.Reward) -> None:
    again = rewardc.from_ir(axes.ir)
    b = batch(100)
    np.testing.assert_array_equal(again.evaluate(**b).total, axes.evaluate(**b).total)
    with pytest.raises(rewardc.CompileError) as e:
        rewardc.from_ir('{"version": 1}')
    assert e.value.diagnostics[0]["code"] == "E0018"
    bad = json.loads(axes.ir)
    bad["terms"][0]["value"] = 10_000  # a node that does not exist
    with pytest.raises(rewardc.CompileError, match="does not validate"):
        rewardc.from_ir(json.dumps(bad))


# Inputs in every form a caller may have them.


def test_dtypes_layouts_and_single_rows(axes: rewardc.Reward) -> None:
    b = batch(64)
    want = axes.evaluate(**b)
    # float32 (compared with the float32 values widened)
    b32 = {k: v.astype(np.float32) for k, v in b.items()}
    got = axes.evaluate(**b32)
    ref = axes.evaluate(**{k: v.astype(np.float64) for k, v in b32.items()})
    np.testing.assert_array_equal(got.total, ref.total)
    # Fortran order, strided views, lists
    np.testing.assert_array_equal(axes.evaluate(**{k: np.asfortranarray(v) for k, v in b.items()}).total, want.total)
    wide = {k: np.hstack([v, -v]) for k, v in b.items()}
    views = {k: v[:, :3] for k, v in wide.items()}
    assert not views["grip"].flags.c_contiguous
    np.testing.assert_array_equal(axes.evaluate(**views).total, want.total)
    doubled = {k: np.repeat(v, 2, axis=0)[::2] for k, v in b.items()}
    np.testing.assert_array_equal(axes.evaluate(**doubled).total, want.total)
    np.testing.assert_array_equal(axes.evaluate(**{k: v.tolist() for k, v in b.items()}).total, want.total)
    # big-endian and misaligned float64
    np.testing.assert_array_equal(axes.evaluate(**{k: v.astype(">f8") for k, v in b.items()}).total, want.total)
    raw = np.zeros(64 * 3 * 8 + 1, dtype=np.uint8)
    odd = np.frombuffer(raw.data, dtype=np.float64, count=64 * 3, offset=1).reshape(64, 3)
    assert not odd.flags.aligned
    odd_b = dict.fromkeys(b, odd)
    np.testing.assert_array_equal(
        axes.evaluate(**odd_b).total, axes.evaluate(**{k: np.zeros((64, 3)) for k in b}).total
    )
    # int inputs
    ints = {k: np.full((5, 3), 1, dtype=np.int64) for k in b}
    np.testing.assert_array_equal(axes.evaluate(**ints).terms["axes"], np.zeros(5))
    # a single row: (3,) in, (1,) out
    one = axes.evaluate(grip=b["grip"][7], achieved=b["achieved"][7], goal=b["goal"][7])
    assert one.total.shape == (1,) and one.success.shape == (1,)
    assert one.total[0] == want.total[7]
    # a single goal broadcast against N rows of the others
    g = b["goal"][3]
    got = axes.evaluate(grip=b["grip"], achieved=b["achieved"], goal=g)
    ref = axes.evaluate(grip=b["grip"], achieved=b["achieved"], goal=np.tile(g, (64, 1)))
    np.testing.assert_array_equal(got.total, ref.total)
    # no rows
    empty = axes.evaluate(**{k: np.zeros((0, 3)) for k in b})
    assert empty.total.shape == (0,) and empty.terms["axes"].shape == (0,) and empty.success.shape == (0,)


SCALARS = """
reward typed
input x: scalar
input done: bool
input v: vec3
param scale = 2
param half = scale / 2
param enabled = true
param offset = vec3(1, 2, 3)
term gated = if enabled and done then scale * x else 0
term shifted = sum(v + offset) * half
"""


def np_typed(x, done, v, scale=2.0, half=None, enabled=True, offset=(1.0, 2.0, 3.0)):
    half = scale / 2 if half is None else half
    gated = np.where(enabled & done, scale * x, 0.0)
    return gated, np.sum(v + np.asarray(offset), axis=-1) * half


def test_params_of_each_type() -> None:
    r = rewardc.loads(SCALARS)
    assert r.params == {"scale": 2.0, "half": 1.0, "enabled": True, "offset": (1.0, 2.0, 3.0)}
    assert r.param_types == {"scale": "scalar", "half": "scalar", "enabled": "bool", "offset": "vec3"}
    assert not r.has_success
    rng = np.random.default_rng(0)
    x, done, v = rng.normal(size=50), rng.random(50) < 0.5, rng.normal(size=(50, 3))

    def check(reward, **kw):
        ev = reward.evaluate(x=x, done=done, v=v)
        assert ev.success is None
        gated, shifted = np_typed(x, done, v, **kw)
        np.testing.assert_allclose(ev.terms["gated"], gated, rtol=1e-12)
        np.testing.assert_allclose(ev.terms["shifted"], shifted, rtol=1e-12)

    check(r)
    # `half` is defined from `scale`, so it follows it
    r4 = r.with_params(scale=4)
    assert r4.params["half"] == 2.0
    check(r4, scale=4.0)
    check(r.with_params(enabled=False), enabled=False)
    check(r.with_params(enabled=np.bool_(False)), enabled=False)
    for offset in [(0, 0, 1), [0.0, 0.0, 1.0], np.array([0.0, 0.0, 1.0]), np.array([0, 0, 1], dtype=np.int32)]:
        got = r.with_params(offset=offset)
        assert got.params["offset"] == (0.0, 0.0, 1.0)
        check(got, offset=(0.0, 0.0, 1.0))
    check(r.with_params(scale=np.float32(3.0)), scale=3.0)
    # overrides stack; the latest wins, and the original is untouched
    stacked = r.with_params(scale=3).with_params(half=10)
    assert stacked.params["scale"] == 3.0 and stacked.params["half"] == 10.0
    check(stacked, scale=3.0, half=10.0)
    assert r.params["scale"] == 2.0
    # load(..., params=...)
    check(rewardc.loads(SCALARS, {"scale": 5, "enabled": False}), scale=5.0, enabled=False)


def test_with_params_paper(axes: rewardc.Reward) -> None:
    b = batch(500)
    loose = axes.with_params(threshold=0.2, weights=(1, 1, 1))
    ev = loose.evaluate(**b)
    _sparse, success = np_sparse(b["achieved"], b["goal"], 0.2)
    np.testing.assert_array_equal(ev.success, success)
    np.testing.assert_allclose(ev.terms["axes"], np_weighted(b["grip"], b["goal"], (1, 1, 1)), rtol=1e-12)
    assert axes.params["threshold"] == 0.05
    same = rewardc.load(PAPER / "axes_priority.reward", params={"threshold": 0.2, "weights": [1, 1, 1]})
    np.testing.assert_array_equal(same.evaluate(**b).total, ev.total)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"treshold": 0.1}, "unknown param `treshold`"),
        ({"threshold": (1, 2, 3)}, "param `threshold` is scalar"),
        ({"weights": 3.0}, "param `weights` is vec3"),
        ({"weights": (1, 2)}, "param `weights`"),
        ({"threshold": "0.1"}, "param `threshold`"),
        ({"threshold": None}, "param `threshold`"),
        ({"threshold": True}, "param `threshold` is scalar"),
    ],
)
def test_bad_params(axes: rewardc.Reward, overrides, match) -> None:
    with pytest.raises(rewardc.CompileError, match=match) as e:
        axes.with_params(**overrides)
    assert isinstance(e.value, ValueError)
    assert e.value.diagnostics[0]["code"] == "E0017"
    with pytest.raises(rewardc.CompileError, match=match):
        rewardc.load(PAPER / "axes_priority.reward", params=overrides)


# Errors.


def test_compile_error_carries_diagnostics() -> None:
    source = "reward a\ninput achieved: vec3\ninput goal: vec3\nterm t = -dist(achievd, goal)\n"
    with pytest.raises(rewardc.CompileError) as e:
        rewardc.loads(source, name="a.reward")
    err = e.value
    assert isinstance(err, ValueError)
    assert str(err).startswith("error[E0003]: unknown name `achievd`")
    assert "--> a.reward:4:16" in str(err) and "did you mean `achieved`?" in str(err)
    [d] = err.diagnostics
    assert d["code"] == "E0003" and d["name"] == "unknown-name" and d["severity"] == "error"
    assert (d["file"], d["line"], d["column"]) == ("a.reward", 4, 16)
    assert d["help"] == "did you mean `achieved`?"
    assert d["labels"][0]["primary"] is True


def test_load_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        rewardc.load(tmp_path / "missing.reward")
    bad = tmp_path / "bad.reward"
    bad.write_bytes(b"reward a\nterm t = \xff\n")
    with pytest.raises(rewardc.CompileError) as e:
        rewardc.load(bad)
    assert e.value.diagnostics[0]["code"] == "E0014"
    assert e.value.diagnostics[0]["file"] == str(bad)
    with pytest.raises(ValueError, match="unknown backend `fast`"):
        rewardc.load(PAPER / "vanilla.reward", backend="fast")
    assert rewardc.load(PAPER / "vanilla.reward", backend="interp").backend == "interp"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda b: b.pop("goal"), "missing input `goal`"),
        (lambda b: b.update(goals=b.pop("goal")), "unknown input `goals`.*did you mean `goal`"),
        (lambda b: b.update(speed=b["goal"]), "unknown input `speed`.*its inputs are `grip`, `achieved`, `goal`"),
        (
            lambda b: b.update(goal=b["goal"][:, :2]),
            r"input `goal` is vec3: expected shape \(N, 3\) or \(3,\), got \(10, 2\)",
        ),
        (lambda b: b.update(goal=b["goal"][:, :, None]), "input `goal` is vec3: expected shape"),
        (lambda b: b.update(goal=1.0), "input `goal` is vec3: expected shape"),
        (lambda b: b.update(goal=b["goal"][:9]), "input `goal` has 9 rows but input `grip` has 10"),
        (lambda b: b.update(goal=[["a", "b", "c"]] * 10), "input `goal` is vec3: expected numbers"),
        (lambda b: b.update(goal="abc"), "input `goal`"),
        (lambda b: b.update(goal=None), "input `goal`"),
        (lambda b: b.update(goal=[[1, 2, 3], [1, 2]]), "input `goal`"),
        (lambda b: b.update(goal=b["goal"].astype(complex)), "input `goal` is vec3: expected numbers, got an array"),
    ],
)
def test_bad_inputs(axes: rewardc.Reward, change, match) -> None:
    b = batch(10)
    change(b)
    with pytest.raises(ValueError, match=match):
        axes.evaluate(**b)


def test_bad_bool_and_scalar_inputs() -> None:
    r = rewardc.loads(SCALARS)
    ok = {"x": np.zeros(4), "done": np.zeros(4, dtype=bool), "v": np.zeros((4, 3))}
    r.evaluate(**ok)
    for bad, match in [
        ({"done": np.zeros(4)}, "input `done` is bool: expected booleans, got an array of float64"),
        ({"done": np.zeros(4, dtype=np.uint8)}, "input `done` is bool"),
        ({"done": ["yes"] * 4}, "input `done` is bool"),
        ({"x": np.zeros((4, 1))}, r"input `x` is scalar: expected shape \(N,\) or \(\), got \(4, 1\)"),
        ({"x": np.zeros(3)}, "input `done` has 4 rows but input `x` has 3"),
        ({"x": "1.0"}, "input `x` is scalar: expected numbers"),
    ]:
        with pytest.raises(ValueError, match=match):
            r.evaluate(**{**ok, **bad})
    # scalars and bools as 0-d values broadcast like single rows
    ev = r.evaluate(x=2.0, done=True, v=np.zeros((4, 3)))
    np.testing.assert_array_equal(ev.terms["gated"], np.full(4, 4.0))


def test_native_layer_rejects_what_python_would_not_send(axes: rewardc.Reward) -> None:
    native = axes._native
    good = [np.zeros((4, 3)) for _ in range(3)]
    native.evaluate(good, 4)
    for columns, n, match in [
        (good[:2], 4, "has 3 inputs, got 2 columns"),
        (good, 5, r"must have shape \[5, 3\]"),
        ([np.zeros((4, 3), dtype=np.float32), *good[1:]], 4, "float64 numpy array"),
        ([np.asfortranarray(np.zeros((4, 3))), *good[1:]], 4, "C-contiguous"),
        ([np.zeros((8, 3))[::2], *good[1:]], 4, "C-contiguous"),
        ([[0.0, 0.0, 0.0]] * 3, 1, "float64 numpy array"),
        ([np.zeros(12), *good[1:]], 4, "must have shape"),
    ]:
        with pytest.raises(ValueError, match=match):
            native.evaluate(columns, n)
    # Without inputs nothing bounds `n` but memory: failures are exceptions, not aborts.
    constant = rewardc.loads("reward c\nparam k = 2\nterm t = k * 3\n")
    np.testing.assert_array_equal(constant.evaluate().total, [6.0])
    with pytest.raises(ValueError, match="too many"):
        constant._native.evaluate([], 10**18)
    with pytest.raises(MemoryError):
        constant._native.evaluate([], 10**12)


# Pickling, threads.


@pytest.mark.parametrize(("dumps", "loads"), [(pickle.dumps, pickle.loads), (None, None)])
def test_pickle_round_trip(axes: rewardc.Reward, dumps, loads) -> None:
    if dumps is None:
        cloudpickle = pytest.importorskip("cloudpickle")
        dumps, loads = cloudpickle.dumps, pickle.loads
    tuned = axes.with_params(weights=(3, 2, 1)).with_params(threshold=0.1)
    b = batch(300)
    for reward in (axes, tuned):
        again = loads(dumps(reward))
        assert isinstance(again, rewardc.Reward)
        assert again.params == reward.params and again.ir == reward.ir and again.backend == reward.backend
        a, e = again.evaluate(**b), reward.evaluate(**b)
        np.testing.assert_array_equal(a.total, e.total)
        np.testing.assert_array_equal(a.success, e.success)
        for t in reward.term_names:
            np.testing.assert_array_equal(a.terms[t], e.terms[t])


def test_pickle_keeps_derived_params_live() -> None:
    r = rewardc.loads(SCALARS).with_params(scale=6)
    again = pickle.loads(pickle.dumps(r))
    assert again.params["half"] == 3.0
    # `half` was not overridden, so it still follows `scale`
    assert again.with_params(scale=10).params["half"] == 5.0


def test_threads_share_one_reward(axes: rewardc.Reward) -> None:
    batches = [batch(200_000, seed) for seed in range(8)]
    serial = [axes.evaluate(**b) for b in batches]
    results: list[rewardc.Evaluation | None] = [None] * 8
    errors: list[BaseException] = []
    start = threading.Barrier(8)

    def work(k: int) -> None:
        try:
            start.wait()
            for _ in range(3):
                results[k] = axes.evaluate(**batches[k])
        except BaseException as e:  # surfaced below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for got, want in zip(results, serial, strict=True):
        assert got is not None
        np.testing.assert_array_equal(got.total, want.total)
        np.testing.assert_array_equal(got.terms["axes"], want.terms["axes"])
        np.testing.assert_array_equal(got.success, want.success)


def test_evaluate_releases_the_gil() -> None:
    # The interpreter: its kernel outlasts the copy of the inputs, made with the GIL held.
    interp = rewardc.load(PAPER / "axes_priority.reward", backend="interp")
    b = batch(1_000_000)
    spans: list[float] = []

    def work() -> None:
        start = time.perf_counter()
        interp.evaluate(**b)
        spans.append(time.perf_counter() - start)

    t = threading.Thread(target=work)
    last, longest = time.perf_counter(), 0.0
    t.start()
    while t.is_alive():  # this loop only runs while the worker does not hold the GIL
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
    t.join()
    assert longest < 0.5 * spans[0], (longest, spans[0])


# The command line.


@pytest.fixture
def broken(tmp_path: Path) -> Path:
    p = tmp_path / "broken.reward"
    p.write_text("reward broken\ninput goal: vec3\nterm t = -norm(gaol)\n")
    return p


@pytest.mark.parametrize("how", ["module", "script"])
def test_cli_forwards_check_to_rust(how: str, broken: Path) -> None:
    if how == "module":
        cmd = [sys.executable, "-m", "rewardc"]
    else:
        script = Path(sys.executable).parent / "rewardc"
        if not script.exists():
            script = shutil.which("rewardc")
            if script is None:
                pytest.skip("the rewardc console script is not installed")
        cmd = [str(script)]
    four = [str(PAPER / f"{name}.reward") for name in ("vanilla", "axes_priority", "z_priority", "manhattan")]
    ok = subprocess.run([*cmd, "check", *four], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    # lints may warn about the paper's rewards; errors would exit 1
    assert "error[" not in ok.stdout and "4 files" in ok.stdout
    bad = subprocess.run([*cmd, "check", str(broken)], capture_output=True, text=True)
    assert bad.returncode == 1
    assert "error[E0003]" in bad.stdout
    usage = subprocess.run([*cmd, "check"], capture_output=True, text=True)
    assert usage.returncode == 2
    explain = subprocess.run([*cmd, "explain", "E0003"], capture_output=True, text=True)
    assert explain.returncode == 0 and "E0003" in explain.stdout


def test_cli_output_interleaves_with_python_output(capfd: pytest.CaptureFixture[str], broken: Path) -> None:
    print("before", end="\n")
    assert cli.run(["check", str(PAPER / "vanilla.reward")]) == 0
    print("between")
    assert cli.run(["check", str(broken)]) == 1
    print("after")
    out = capfd.readouterr().out
    assert out.index("before") < out.index("1 file") < out.index("between")
    assert out.index("between") < out.index("error[E0003]") < out.index("after")


def test_cli_without_its_binary_is_a_clear_error(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    monkeypatch.setattr(cli, "BINARY", tmp_path / "bin" / "rewardc")
    with pytest.raises(SystemExit) as e:
        cli.run(["check", str(PAPER / "vanilla.reward")])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "is missing" in err and str(tmp_path / "bin" / "rewardc") in err


def test_the_extension_does_not_carry_the_command_line() -> None:
    # One command line: the binary's (clap is linked there, not into the extension).
    assert not hasattr(_native, "cli_main")
    assert b"clap_builder" not in Path(_native.__file__).read_bytes()
    assert b"clap_builder" in cli.BINARY.read_bytes()


def test_cli_dispatches_python_subcommands(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[list[str]] = []
    monkeypatch.setitem(cli.SUBCOMMANDS, "hello", lambda args: seen.append(args) or 3)
    with pytest.raises(SystemExit) as e:
        cli.main(["hello", "--x", "1"])
    assert e.value.code == 3 and seen == [["--x", "1"]]


@pytest.mark.parametrize("name", ["vanilla", "z_priority", "axes_priority", "manhattan"])
def test_backends_agree_bit_for_bit(name: str) -> None:
    rng = np.random.default_rng(7)
    n = 1001
    batch = {k: rng.uniform(0.0, 2.0, size=(n, 3)) for k in ("grip", "achieved", "goal")}
    batch["goal"][::7] = np.nan
    batch["grip"][::11] = -0.0
    jit = rewardc.load(PAPER / f"{name}.reward", backend="jit")
    interp = rewardc.load(PAPER / f"{name}.reward", backend="interp")
    used = {i.name for i in jit.inputs}
    a = jit.evaluate(**{k: v for k, v in batch.items() if k in used})
    b = interp.evaluate(**{k: v for k, v in batch.items() if k in used})
    # Same bits, NaN included (NaN payloads may differ; NaN positions may not).
    for x, y in [(a.total, b.total), *((a.terms[t], b.terms[t]) for t in jit.term_names)]:
        assert np.array_equal(np.isnan(x), np.isnan(y))
        assert np.array_equal(x[~np.isnan(x)].view(np.uint64), y[~np.isnan(y)].view(np.uint64))
    assert np.array_equal(a.success, b.success)
