batch_size: 256
buffer_size: 1000000
gamma: 0.98
learning_rate: 0.001
tau: 0.05
learning_starts: 100
train_freq: [1, episode]
gradient_steps: 40
noise_type: normal
noise_std: 0.2
random_eps: 0.3
policy_kwargs:
  net_arch: [256, 256, 256]
normalize:
  norm_obs: true
  norm_reward: false
  clip_obs: 5.0
replay_buffer_kwargs:
  goal_selection_strategy: future
  n_sampled_goal: 4
