"""`rewardc train`: Stable-Baselines3 (+ HER) on a Gymnasium-Robotics task with a compiled reward.

    rewardc train rewards/paper/axes_priority.reward --env FetchReach-v4 --algo sac \\
        --timesteps 5000 --seed 0 --out runs/axes

What a run directory holds:

| file | what |
| --- | --- |
| `run.json` | reward (name, path, params, IR), env, algo, seed, timesteps, hyperparameters and their sources, the effective wrappers and normalization, provenance (git commit and dirty flag, versions, full command, CPU), result |
| `evaluations.csv` | one row per evaluation: `timesteps, success_rate, mean_reward, std_reward, mean_ep_length, wall_time` |
| `progress.csv`, `tb/` | SB3's logs (CSV, TensorBoard): `rollout/*`, `train/*`, `eval/*` (with `eval/success_rate`) and `rewardc/term/NAME` (the mean of each term per step) |
| `checkpoints/step_N/` | `model.zip`, `replay_buffer.pkl` (and `vecnormalize.pkl`) and `checkpoint.json` (their sizes and SHA-256), every `--checkpoint-freq` steps, on SIGINT/SIGTERM and at the end; `checkpoints/latest.json` names the newest |
| `.lock` | held (`flock`) while a process trains into the directory; a second one is refused |
| `model.zip` (`vecnormalize.pkl`) | the final model (and its observation normalization) |

`--resume` continues from `checkpoints/latest.json` in the same directory:
model, replay buffer, normalization statistics, timestep count and wall time
(the random number generators are not restored, so a resumed run is not
bit-identical to an uninterrupted one). Logged rows past the checkpoint are
dropped, so the logs read as one run.

Interruption (see `rewardc.studies.checkpoint`). Every file is written atomically
(a temporary file in the same directory, `fsync`, `os.replace`), a
checkpoint directory is renamed into place only when all its files are on
disk, and `latest.json` moves after that, so a run killed at any moment
(SIGKILL included) resumes from its last checkpoint and loses at most one
checkpoint interval. SIGINT or SIGTERM checkpoints at the next step and
stops (exit code 130 or 143, `run.json` status `interrupted`); a second
signal stops at once. `--resume` checks every checkpoint file against its
manifest before loading it: a truncated or corrupt checkpoint, `run.json`
or `latest.json` is a `RunFileError` naming the file (exit code 2 from the
command line), and nothing in the directory is written.

Reward normalization is off unless `--norm-reward` is given (with a
warning): `VecNormalize(norm_reward=True)` divides every training reward by
the running std of the discounted return, which removes the scale of the
very reward a reward study varies. Observation normalization follows the
hyperparameters' `normalize` (on for the zoo's Fetch entries).
`run.json` records what ran: `wrappers` (the training and evaluation
wrapper chains) and `normalization`.

`train(...)` is the same from Python.

SB3 loads a HER model only with an environment (it rebuilds the replay
buffer), so load `model.zip` with the same wrapped task, and its
normalization when the run used one:

    venv = DummyVecEnv([lambda: rewardc.wrap(gym.make("FetchReach-v4"), reward)])
    venv = VecNormalize.load("DIR/vecnormalize.pkl", venv); venv.training = False
    model = SAC.load("DIR/model.zip", env=venv)
"""

from ..records import EVALUATION_COLUMNS
from .cli import build_parser, main
from .run import TrainResult, train

__all__ = ["EVALUATION_COLUMNS", "TrainResult", "build_parser", "main", "train"]
