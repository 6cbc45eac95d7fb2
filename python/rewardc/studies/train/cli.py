"""`rewardc train ...`: the command line of :func:`rewardc.studies.train.train`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from .. import checkpoint as _ckpt
from .. import hyperparams as hyper
from ..runfiles import RunFileError
from .run import TrainResult, train

__all__ = ["build_parser", "main"]


def _key_value(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key.strip(), hyper.parse_value(value)


def _param_value(text: str) -> tuple[str, Any]:
    """`--param NAME=VALUE`: a number, true/false, or `x,y,z` for a vec3."""
    key, value = _key_value(text)
    if isinstance(value, str) and "," in value:
        value = tuple(float(x) for x in value.split(","))
    elif isinstance(value, list):
        value = tuple(float(x) for x in value)
    return key, value


def build_parser(prog: str = "rewardc train") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        description="Train a Stable-Baselines3 agent (with HER on goal-conditioned tasks) on a compiled reward.",
    )
    p.add_argument("reward", help="the .reward file")
    p.add_argument("--env", default="FetchReach-v4", help="Gymnasium env id (default: %(default)s)")
    p.add_argument("--algo", default="sac", choices=hyper.ALGOS, help="default: %(default)s")
    p.add_argument("--timesteps", type=int, help="total environment steps (default: the zoo's n_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="the run directory")
    p.add_argument("--hyperparams", metavar="FILE.yaml", help="overrides of the zoo defaults")
    p.add_argument(
        "--hp",
        metavar="KEY=VALUE",
        action="append",
        type=_key_value,
        default=[],
        help="one more hyperparameter override (YAML value; `a.b=v` sets key b of mapping a); repeatable",
    )
    p.add_argument(
        "--param",
        metavar="NAME=VALUE",
        action="append",
        type=_param_value,
        default=[],
        help="override a reward param (number, true/false, or x,y,z); repeatable",
    )
    her = p.add_mutually_exclusive_group()
    her.add_argument("--her", dest="her", action="store_true", default=None, help="use HER (default on goal envs)")
    her.add_argument("--no-her", dest="her", action="store_false", help="train without HER")
    p.add_argument("--eval-freq", type=int, default=500, help="evaluate every N timesteps (default: %(default)s)")
    p.add_argument("--eval-episodes", type=int, default=10, help="episodes per evaluation (default: %(default)s)")
    p.add_argument(
        "--checkpoint-freq", type=int, default=5000, help="checkpoint every N timesteps (default: %(default)s)"
    )
    p.add_argument("--keep-checkpoints", type=int, default=2, help="checkpoints to keep (default: %(default)s)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its latest checkpoint")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress-bar",
        dest="progress_bar",
        action="store_true",
        default=None,
        help="show a progress bar (default: when stdout is a terminal)",
    )
    bar.add_argument("--no-progress-bar", dest="progress_bar", action="store_false")
    p.add_argument(
        "--norm-reward",
        action="store_true",
        help="normalize the training reward (VecNormalize norm_reward); off by default: it rescales the reward being studied",
    )
    p.add_argument(
        "--torch-threads", type=int, default=1, help="torch threads (default: %(default)s; 0 = torch's choice)"
    )
    p.add_argument("--device", default="cpu", help="torch device (default: %(default)s)")
    p.add_argument("-v", "--verbose", action="count", default=0, help="print SB3's log table")
    return p


def _print_summary(result: TrainResult) -> None:
    print(f"{'timesteps':>10}  {'success':>7}  {'reward':>9}  {'wall s':>7}")
    for row in result.evaluations:
        print(
            f"{int(row['timesteps']):>10}  {row['success_rate']:>7.2f}  {row['mean_reward']:>9.2f}  {row['wall_time']:>7.1f}"
        )
    print(f"model: {result.model_path}  ({result.timesteps} timesteps, {result.wall_time:.1f} s)")


def main(argv: Sequence[str] | None = None) -> int:
    """`rewardc train ...`; `argv` excludes the program and subcommand names."""
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    _ckpt.stop_with_parent()
    try:
        result = train(
            args.reward,
            out=args.out,
            env=args.env,
            algo=args.algo,
            timesteps=args.timesteps,
            seed=args.seed,
            hyperparams=args.hyperparams,
            overrides=dict(args.hp),
            params=dict(args.param),
            her=args.her,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            keep_checkpoints=args.keep_checkpoints,
            resume=args.resume,
            progress_bar=args.progress_bar,
            verbose=args.verbose,
            torch_threads=args.torch_threads or None,
            device=args.device,
            norm_reward=args.norm_reward,
        )
    except RunFileError as e:
        _ckpt.print_error(e)
        return 2
    except (ValueError, FileExistsError, FileNotFoundError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except _ckpt.TrainingInterrupted as e:
        print(f"error: {e}", file=sys.stderr)
        print("  help: continue it with the same command and `--resume`", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:
        print(
            "error: interrupted; the latest complete checkpoint (if any) is intact: continue with `--resume`",
            file=sys.stderr,
        )
        return 130
    _print_summary(result)
    return 0
