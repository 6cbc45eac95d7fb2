"""Throwaway probe of the pinned Python environment (see python/ENV_NOTES.md).

Run:  .venv/bin/python python/tests/probe_env.py
Not a pytest test module (no test_ functions); it prints facts and exits non-zero on failure.
"""

from __future__ import annotations

import io
import sys
import tempfile
import time
import warnings
from importlib.metadata import version

import numpy as np


def section(title: str) -> None:
    print(f"\n=== {title} ===", flush=True)


def make_tagged_her():
    """HerReplayBuffer subclass with an extra per-transition array (defined at module level: pickle
    stores classes by qualified name, so a class defined inside a function cannot be pickled)."""
    global TaggedHer
    from stable_baselines3 import HerReplayBuffer

    class TaggedHer(HerReplayBuffer):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.extra = np.zeros((self.buffer_size, self.n_envs, 2), dtype=np.float32)

        def add(self, obs, next_obs, action, reward, done, infos):
            self.extra[self.pos] = np.stack([next_obs["achieved_goal"][:, 0], reward], axis=-1)
            super().add(obs, next_obs, action, reward, done, infos)

    TaggedHer.__qualname__ = "TaggedHer"
    return TaggedHer


def describe_obs(obs: dict) -> str:
    return ", ".join(f"{k}: shape={v.shape} dtype={v.dtype}" for k, v in obs.items())


def main() -> int:
    section("versions")
    for pkg in [
        "numpy",
        "gymnasium",
        "gymnasium-robotics",
        "mujoco",
        "stable-baselines3",
        "sb3-contrib",
        "torch",
        "tensorboard",
        "pandas",
        "matplotlib",
        "pyyaml",
        "tqdm",
        "rich",
        "pytest",
        "maturin",
    ]:
        print(f"{pkg}=={version(pkg)}")
    print("python", sys.version.split()[0])

    import torch

    default_threads = torch.get_num_threads()
    # Small-MLP SAC on this 2-core box: 1 intra-op thread is about as fast uncontended and ~10x faster
    # when other processes (cargo builds, CI) compete for the cores (OpenMP spin-waiting). See ENV_NOTES.md.
    import os

    torch.set_num_threads(int(os.environ.get("PROBE_TORCH_THREADS", "1")))
    print(
        "torch.cuda.is_available():",
        torch.cuda.is_available(),
        " torch default threads:",
        default_threads,
        " using:",
        torch.get_num_threads(),
    )

    import gymnasium as gym
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    fetch_ids = sorted(k for k in gym.registry if k.startswith("Fetch"))
    print("registered Fetch ids:", fetch_ids)

    for env_id in ["FetchReach-v4", "FetchPickAndPlace-v4"]:
        section(env_id)
        env = gym.make(env_id)
        obs, info = env.reset(seed=0)
        print("reset obs:", describe_obs(obs))
        print("reset info:", info)
        print("observation_space:", env.observation_space)
        print("action_space:", env.action_space)
        obs2, rew, term, trunc, info = env.step(env.action_space.sample())
        print("step obs:", describe_obs(obs2))
        print(f"step reward={rew!r} type={type(rew).__name__} terminated={term!r} truncated={trunc!r}")
        print("step info:", {k: (v, type(v).__name__) for k, v in info.items()})
        u = env.unwrapped
        print("unwrapped type:", type(u).__mro__[:3])
        print("distance_threshold:", u.distance_threshold, " reward_type:", u.reward_type)
        print("spec.max_episode_steps:", env.spec.max_episode_steps)
        print("n_substeps:", u.n_substeps, " model.opt.timestep:", u.model.opt.timestep, " dt:", u.dt)
        print("obs['observation'][0:3]:", obs2["observation"][0:3], " achieved_goal:", obs2["achieved_goal"])
        grip = u._utils.get_site_xpos(u.model, u.data, "robot0:grip")
        print("robot0:grip site xpos:", grip, " == observation[0:3]:", np.allclose(grip, obs2["observation"][0:3]))
        if u.has_object:
            objp = u._utils.get_site_xpos(u.model, u.data, "object0")
            print(
                "object0 xpos:",
                objp,
                " == achieved_goal:",
                np.allclose(objp, obs2["achieved_goal"]),
                " == observation[3:6]:",
                np.allclose(objp, obs2["observation"][3:6]),
            )

        # compute_reward: single and batched
        r1 = u.compute_reward(obs2["achieved_goal"], obs2["desired_goal"], info)
        print(
            f"compute_reward single (3,): value={r1!r} type={type(r1).__name__} dtype={np.asarray(r1).dtype} "
            f"shape={np.shape(r1)}"
        )
        n = 5
        rng = np.random.default_rng(0)
        ag = obs2["achieved_goal"][None] + rng.normal(0, 0.05, size=(n, 3))
        dg = np.repeat(obs2["desired_goal"][None], n, axis=0)
        ag[0] = dg[0]  # one exact success
        rN = u.compute_reward(ag, dg, [{} for _ in range(n)])
        print(f"compute_reward batched (N=5,3): value={rN!r} dtype={rN.dtype} shape={rN.shape}")
        sN = u._is_success(ag, dg)
        print(f"_is_success batched: value={sN!r} dtype={sN.dtype} shape={sN.shape}")
        s1 = u._is_success(obs2["achieved_goal"], obs2["desired_goal"])
        print(f"_is_success single: value={s1!r} type={type(s1).__name__}")
        # float32 goals too (what SB3 feeds if obs space were float32; Fetch spaces are float64)
        rN32 = u.compute_reward(ag.astype(np.float32), dg.astype(np.float32), None)
        print(f"compute_reward batched float32 inputs, info=None: dtype={rN32.dtype} shape={rN32.shape}")

        # episode length / truncation
        env.reset(seed=1)
        steps = 0
        while True:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            steps += 1
            if term or trunc:
                break
        print(f"random episode ended after {steps} steps (terminated={term}, truncated={trunc})")

        t0 = time.perf_counter()
        env.reset(seed=2)
        for _ in range(1000):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if term or trunc:
                env.reset()
        print(f"raw env speed: {1000 / (time.perf_counter() - t0):.0f} steps/s (random actions)")
        env.close()

    section("env checkers on FetchReach-v4")
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for name, fn, make in [
        # NOTE: skip_render_check=True is REQUIRED headless: the render check re-makes the env via
        # env.spec.make(render_mode=m) for every m in metadata["render_modes"], incl. "human", and GLFW
        # then aborts the whole process (glfwGetVideoMode: Assertion `monitor != NULL' failed).
        (
            "gymnasium.utils.env_checker.check_env(env.unwrapped, skip_render_check=True)",
            lambda e: gym_check_env(e, skip_render_check=True),
            lambda: gym.make("FetchReach-v4").unwrapped,
        ),
        (
            "gymnasium.utils.env_checker.check_env(gym.make(...), skip_render_check=True)",
            lambda e: gym_check_env(e, skip_render_check=True),
            lambda: gym.make("FetchReach-v4"),
        ),
        (
            "stable_baselines3.common.env_checker.check_env(gym.make(...))  [skip_render_check=True is its default]",
            sb3_check_env,
            lambda: gym.make("FetchReach-v4"),
        ),
        (
            "stable_baselines3.common.env_checker.check_env(env.unwrapped)",
            sb3_check_env,
            lambda: gym.make("FetchReach-v4").unwrapped,
        ),
    ]:
        env = make()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                fn(env)
                status = "OK"
            except Exception as e:
                status = f"RAISED {type(e).__name__}: {e}"
        print(f"{name}: {status}; {len(caught)} warning(s)")
        for w in caught:
            print(f"   - {w.category.__name__}: {str(w.message)[:300]}")
        env.close()

    section("SB3 SAC + HerReplayBuffer on FetchReach-v4, 1000 steps")
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make("FetchReach-v4")
    with tempfile.TemporaryDirectory() as tmp:
        model = SAC(
            "MultiInputPolicy",
            env,
            replay_buffer_class=HerReplayBuffer,
            replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
            learning_starts=200,
            verbose=0,
            seed=0,
            tensorboard_log=tmp,
        )
        rb = model.replay_buffer
        print("replay buffer class:", type(rb).__name__, " buffer_size:", rb.buffer_size, " n_envs:", rb.n_envs)
        print("model.env:", type(model.env).__name__, " batch_size:", model.batch_size, " device:", model.device)
        t0 = time.perf_counter()
        model.learn(total_timesteps=1000, progress_bar=True)
        dt = time.perf_counter() - t0
        print(f"learn(1000) took {dt:.1f}s  ({1000 / dt:.0f} steps/s; 800 gradient steps)")
        print("rb.pos:", rb.pos, " ep_length[:3]:", rb.ep_length[:3, 0], " ep_start[48:52]:", rb.ep_start[48:52, 0])
        print("stored arrays:")
        for k, v in rb.observations.items():
            print(f"   observations[{k!r}]: {v.shape} {v.dtype}")
        for attr in ["actions", "rewards", "dones", "timeouts", "ep_start", "ep_length", "infos"]:
            a = getattr(rb, attr)
            print(f"   {attr}: {a.shape} {a.dtype}")
        batch = rb.sample(256)
        print(
            "sample(256): rewards",
            tuple(batch.rewards.shape),
            batch.rewards.dtype,
            " obs['desired_goal']",
            tuple(batch.observations["desired_goal"].shape),
            " dones",
            tuple(batch.dones.shape),
        )
        print(
            "   real part mean reward:",
            float(batch.rewards[: 256 - int(rb.her_ratio * 256)].mean()),
            " virtual part mean reward:",
            float(batch.rewards[256 - int(rb.her_ratio * 256) :].mean()),
        )

        # Save/load round-trip of a HerReplayBuffer subclass with an extra array.
        section("HerReplayBuffer subclass with extra array: save_replay_buffer/load_replay_buffer")

        TaggedHer = make_tagged_her()
        m2 = SAC(
            "MultiInputPolicy",
            env,
            replay_buffer_class=TaggedHer,
            replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
            learning_starts=200,
            seed=0,
        )
        m2.learn(total_timesteps=120)  # mid-episode stop (pos 120, episode 3 unfinished)
        path = f"{tmp}/rb.pkl"
        m2.save_replay_buffer(path)
        import os

        print(
            f"save_replay_buffer pickle size (buffer_size={m2.replay_buffer.buffer_size}, 120 transitions stored):",
            f"{os.path.getsize(path) / 1e6:.1f} MB",
        )
        m3 = SAC(
            "MultiInputPolicy",
            env,
            replay_buffer_class=TaggedHer,
            replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
            learning_starts=200,
            seed=0,
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            m3.load_replay_buffer(path)
        rb3 = m3.replay_buffer
        print(
            "loaded type:",
            type(rb3).__name__,
            " extra survived:",
            np.array_equal(rb3.extra, m2.replay_buffer.extra),
            " extra nonzero rows:",
            int((rb3.extra != 0).any(axis=(1, 2)).sum()),
            " env set:",
            rb3.env is not None,
        )
        print("load warnings:", [str(w.message).splitlines()[0] for w in caught])
        print(
            "after truncate_last_trajectory: dones[119]",
            rb3.dones[119, 0],
            " timeouts[119]",
            rb3.timeouts[119, 0],
            " ep_length[100]",
            rb3.ep_length[100, 0],
        )

        # model.save() excludes the replay buffer
        buf = io.BytesIO()
        m2.save(buf)
        print(
            "model.save zip size:",
            len(buf.getvalue()),
            "bytes (replay_buffer is in _excluded_save_params:",
            "replay_buffer" in m2._excluded_save_params(),
            ")",
        )

    section("sb3_contrib TQC + HER smoke (300 steps)")
    from sb3_contrib import TQC

    t0 = time.perf_counter()
    tqc = TQC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        learning_starts=200,
        seed=0,
    )
    tqc.learn(total_timesteps=300)
    print(f"TQC learn(300) OK in {time.perf_counter() - t0:.1f}s")
    env.close()

    print("\nPROBE OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
