# SAC hyperparameters, keyed by env id and then by preset (see ppo.yml for the keys).
HexapodCPG-v0:
  quick:
    total_timesteps: 40000
    n_envs: 2
    env_kwargs: {}
    normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0, gamma: 0.99}
    warm_start: {baseline: speed_rule_uncalibrated, steps: 12000, epochs: 30, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: [256, 256], activation_fn: relu}
    learning_rate: 0.0003
    buffer_size: 300000
    batch_size: 256
    learning_starts: 2000
    train_freq: 1
    gradient_steps: 1
    gamma: 0.99
    tau: 0.005
    ent_coef: auto
    eval_freq: 10000
    eval_episodes: 5
    checkpoint_freq: 20000
  full:
    total_timesteps: 1000000
    n_envs: 2
    env_kwargs:
      friction_range: [0.6, 1.0]
      mass_scale_range: [0.9, 1.1]
      servo_gain_range: [0.8, 1.2]
      latency_ticks_range: [0, 1]
    normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0, gamma: 0.99}
    warm_start: {baseline: speed_rule_uncalibrated, steps: 20000, epochs: 30, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: [256, 256], activation_fn: relu}
    learning_rate: 0.0003
    buffer_size: 1000000
    batch_size: 256
    learning_starts: 5000
    train_freq: 1
    gradient_steps: 1
    gamma: 0.99
    tau: 0.005
    ent_coef: auto
    eval_freq: 50000
    eval_episodes: 10
    checkpoint_freq: 100000
