"""Default hyperparameters for `rewardc train`, taken from rl-baselines3-zoo, and YAML overrides.

Every default records where it comes from; `run.json` keeps that record.
The zoo (DLR-RM/rl-baselines3-zoo, `hyperparams/*.yml`) names the Fetch
tasks `-v1`; the entries apply unchanged to the `-v4` tasks (same MuJoCo
models, observations and rewards, on the `mujoco` bindings).

| task family | algo | zoo entry | what it says |
| --- | --- | --- | --- |
| FetchReach | sac | `sac.yml` FetchReach-v1 | MultiInputPolicy, buffer 1e6, batch 256, gamma 0.95, lr 1e-3, learning_starts 1000, ent_coef auto, normalize, HER future/4, net_arch [64, 64], 20k steps |
| FetchReach | tqc | `tqc.yml` FetchReach-v1 | the same, with n_critics 1 |
| FetchPush, FetchPickAndPlace, FetchSlide | tqc | `tqc.yml` FetchPush-v1 (`her-defaults`; PickAndPlace inherits it, Slide has 3e6 steps) | MultiInputPolicy, buffer 1e6, batch 2048, gamma 0.95, lr 1e-3, tau 0.05, HER future/4, net_arch [512, 512, 512], n_critics 2, 1e6 steps |

The zoo has no Fetch entry for the other pairs. For them we carry the entry
of the same task over (SAC from TQC on the Push family, without the
TQC-only keys; TD3 and DDPG from SAC/TQC without `ent_coef` and `n_critics`)
and add the zoo's usual exploration noise for TD3/DDPG (`noise_type:
normal`, `noise_std: 0.1`, as most of `td3.yml`/`ddpg.yml`). Each such value
is marked "carried over" in its source.

One change to the zoo: `buffer_size` is capped at the run's timesteps by
`rewardc.studies.train` (a buffer larger than the run never fills, so training is
the same, and SB3's HER sampling scans the whole buffer on every batch).

A YAML file overrides any key. It is either a flat mapping of
hyperparameters or, zoo style, a mapping from env id to one (the `-v4` id,
or the zoo's `-v1` alias). Mapping values (`policy_kwargs`,
`replay_buffer_kwargs`) merge key by key into the defaults. Zoo strings
such as `"dict(net_arch=[64, 64])"` and `lin_1e-3` schedules are accepted.
"""

from __future__ import annotations

import ast
import copy
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["ALGOS", "Hyperparams", "apply", "defaults", "load_file", "parse_value", "resolve"]

ALGOS = ("sac", "td3", "ddpg", "tqc")

_ZOO = "rl-baselines3-zoo hyperparams/"
_SB3_DEFAULT = "SB3 default (the zoo entry does not set it)"

# Keys `rewardc.studies.train` reads itself; the rest go to the algorithm's constructor.
SPECIAL_KEYS = ("n_timesteps", "policy", "normalize", "noise_type", "noise_std", "replay_buffer_class")


class Hyperparams(dict[str, Any]):
    """The hyperparameters of a run (a dict) and, in `.sources`, where each one comes from."""

    def __init__(self, values: Mapping[str, Any] | None = None, sources: Mapping[str, str] | None = None):
        super().__init__(values or {})
        self.sources: dict[str, str] = dict(sources or {})

    def copy(self) -> Hyperparams:
        return Hyperparams(copy.deepcopy(dict(self)), self.sources)


def _task(env_id: str) -> str:
    """`FetchPickAndPlaceDense-v4` -> `FetchPickAndPlace`."""
    name = env_id.split("/")[-1].split("-v")[0]
    return name[: -len("Dense")] if name.endswith("Dense") else name


def _reach(algo: str) -> Hyperparams:
    src_sac = _ZOO + "sac.yml FetchReach-v1"
    src = {"sac": src_sac, "tqc": _ZOO + "tqc.yml FetchReach-v1"}.get(algo, src_sac + " (carried over)")
    hp = Hyperparams()

    def put(key: str, value: Any, source: str = src) -> None:
        hp[key] = value
        hp.sources[key] = source

    put("n_timesteps", 20_000)
    put("policy", "MultiInputPolicy")
    put("buffer_size", 1_000_000)
    put("batch_size", 256)
    put("gamma", 0.95)
    put("learning_rate", 1e-3)
    put("learning_starts", 1000)
    put("normalize", True)
    put("replay_buffer_kwargs", {"goal_selection_strategy": "future", "n_sampled_goal": 4})
    if algo in ("sac", "tqc"):
        put("ent_coef", "auto")
    put("policy_kwargs", {"net_arch": [64, 64], **({"n_critics": 1} if algo == "tqc" else {})})
    if algo in ("td3", "ddpg"):
        put("noise_type", "normal", _ZOO + f"{algo}.yml usual exploration noise (carried over)")
        put("noise_std", 0.1, _ZOO + f"{algo}.yml usual exploration noise (carried over)")
    return hp


def _push(algo: str, task: str) -> Hyperparams:
    src = _ZOO + "tqc.yml FetchPush-v1 (her-defaults)"
    if task == "FetchPickAndPlace":
        src = _ZOO + "tqc.yml FetchPickAndPlace-v1 (<<: her-defaults)"
    elif task == "FetchSlide":
        src = _ZOO + "tqc.yml FetchSlide-v1 (<<: her-defaults)"
    if algo != "tqc":
        src += " (carried over)"
    hp = Hyperparams()

    def put(key: str, value: Any, source: str = src) -> None:
        hp[key] = value
        hp.sources[key] = source

    put("n_timesteps", 3_000_000 if task == "FetchSlide" else 1_000_000)
    put("policy", "MultiInputPolicy")
    put("buffer_size", 1_000_000)
    put("batch_size", 2048)
    put("gamma", 0.95)
    put("learning_rate", 1e-3)
    put("tau", 0.05)
    put("replay_buffer_kwargs", {"goal_selection_strategy": "future", "n_sampled_goal": 4})
    put("policy_kwargs", {"net_arch": [512, 512, 512], **({"n_critics": 2} if algo == "tqc" else {})})
    if algo in ("td3", "ddpg"):
        put("noise_type", "normal", _ZOO + f"{algo}.yml usual exploration noise (carried over)")
        put("noise_std", 0.1, _ZOO + f"{algo}.yml usual exploration noise (carried over)")
    # HER can only sample finished episodes (50 steps): learning must start after the first one.
    put("learning_starts", 100, _SB3_DEFAULT)
    return hp


def defaults(env_id: str, algo: str) -> Hyperparams:
    """The default hyperparameters for `algo` on `env_id`, with their sources."""
    algo = algo.lower()
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm `{algo}`; choose one of {', '.join(ALGOS)}")
    task = _task(env_id)
    if task in ("FetchPush", "FetchPickAndPlace", "FetchSlide"):
        return _push(algo, task)
    hp = _reach(algo)
    if task != "FetchReach":
        for key in hp.sources:
            hp.sources[key] += f"; {env_id} has no zoo entry, FetchReach's is used"
    return hp


def parse_value(text: str) -> Any:
    """A value written in a YAML file or on the command line (`--hp KEY=VALUE`)."""
    import yaml

    return yaml.safe_load(text)


_DICT_CALL = re.compile(r"^\s*dict\s*\(")


def _zoo_literal(value: Any) -> Any:
    """The zoo writes mappings as Python source, `"dict(net_arch=[64, 64], n_critics=1)"`: read those."""
    if not (isinstance(value, str) and _DICT_CALL.match(value)):
        return value
    node = ast.parse(value.strip(), mode="eval").body
    if not (
        isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args
    ):
        raise ValueError(f"cannot read {value!r}: write a mapping")
    return {kw.arg: ast.literal_eval(kw.value) for kw in node.keywords}


def load_file(path: str | Path, env_id: str | None = None) -> dict[str, Any]:
    """The overrides in a YAML file: its section for `env_id` if it has one (zoo style), else the whole mapping."""
    import yaml

    data = yaml.safe_load(Path(path).read_text()) or {}
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: expected a mapping of hyperparameters, got {type(data).__name__}")
    if env_id is not None:
        for key in (env_id, re.sub(r"-v\d+$", "-v1", env_id)):
            if isinstance(data.get(key), Mapping):
                return dict(data[key])
    return dict(data)


def apply(hp: Hyperparams, overrides: Mapping[str, Any], source: str) -> Hyperparams:
    """A copy of `hp` with `overrides` on top (mapping values merge key by key), each recorded as from `source`."""
    hp = hp.copy()
    for key, value in overrides.items():
        value = _zoo_literal(value)
        if isinstance(value, Mapping) and isinstance(hp.get(key), Mapping):
            merged = dict(hp[key])
            merged.update(value)
            value = merged
        hp[key] = value
        hp.sources[key] = source
    return hp


def resolve(
    env_id: str, algo: str, overrides: Mapping[str, Any] | None = None, source: str = "override"
) -> Hyperparams:
    """The defaults for `(env_id, algo)` with `overrides` applied on top (see `apply`)."""
    return apply(defaults(env_id, algo), overrides or {}, source)
