batch_size: 256
buffer_size: 1000000
gamma: 0.98
gradient_steps: 40
learning_rate: 0.001
learning_starts: 100
noise_std: 0.2
noise_type: normal
normalize:
  clip_obs: 5.0
  norm_obs: true
  norm_reward: false
policy_kwargs:
  net_arch:
  - 256
  - 256
  - 256
random_eps: 0.3
replay_buffer_kwargs:
  goal_selection_strategy: future
  n_sampled_goal: 4
tau: 0.05
train_freq:
- 1
- episode
