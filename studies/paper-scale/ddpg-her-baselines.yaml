# DDPG+HER as OpenAI baselines' HER (baselines/her/experiment/config.py DEFAULT_PARAMS), which the paper
# used, translated to Stable-Baselines3 keys for `rewardc train/sweep --hyperparams`.
#
#   baselines                          here
#   layers 3 x hidden 256              policy_kwargs.net_arch [256, 256, 256]
#   Q_lr = pi_lr = 0.001               learning_rate 0.001
#   polyak 0.95                        tau 0.05
#   buffer_size 1e6, batch_size 256    the same
#   gamma 1 - 1/T = 0.98 (T = 50)      gamma 0.98
#   a cycle: 1 episode per worker      train_freq [1, episode], gradient_steps 40: 40 gradient steps after
#   (num_env 1), then n_batches 40     every episode (50 steps), 0.8 per step; 50 cycles = the paper's epoch
#                                      of 2,500 steps with one worker
#   noise_eps 0.2 (Gaussian)           noise_type normal, noise_std 0.2
#   replay_k 4, strategy future        replay_buffer_kwargs as here
#   normalizer, clip_obs 200           normalize (observations only)
#
# Not translatable to SB3 (so this is close to, not the same as, the paper's learner):
# action_l2 1.0 (a penalty on the actor's action magnitude), clip_return, and the per-cycle (rather
# than per-step) target-network update. random_eps 0.3 (a uniformly random action 30 % of the time)
# is now `random_eps: 0.3` (rewardc.studies.algos.EpsilonRandomDDPG); studies/fetchpickandplace-v4 ran
# without it, with this file as it is. The paper-scale study is studies/fetchpickandplace-v4-paper/study.toml.
batch_size: 256
buffer_size: 1000000
gamma: 0.98
learning_rate: 0.001
tau: 0.05
learning_starts: 1000
train_freq: [1, episode]
gradient_steps: 40
noise_type: normal
noise_std: 0.2
policy_kwargs:
  net_arch: [256, 256, 256]
normalize:
  norm_obs: true
  norm_reward: false
replay_buffer_kwargs:
  goal_selection_strategy: future
  n_sampled_goal: 4
