# PPO hyperparameters, keyed by env id and then by preset (rl-baselines3-zoo style: nothing
# of this is hard-coded in train/). Every run writes the resolved set to its config.yml.
#
#   n_envs           SubprocVecEnv workers (one per core here)
#   env_kwargs       keyword arguments of the env (see the class docstring)
#   normalize        VecNormalize arguments
#   warm_start       behaviour cloning of a baseline before RL (train/warm_start.py); null: none
#   policy_kwargs    net_arch, activation_fn (tanh | relu), log_std_init
#   eval_*           EvalCallback; checkpoint_freq: CheckpointCallback (env steps)
#   everything else  the algorithm's keyword arguments
HexapodCPG-v0:
  quick:
    total_timesteps: 160000
    n_envs: 2
    env_kwargs: {action_mode: shared}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
    warm_start: {baseline: speed_rule, steps: 16000, epochs: 150, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -2.0}
    learning_rate: 0.00003
    n_steps: 1024
    batch_size: 256
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.1
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    target_kl: 0.03
    eval_freq: 20000
    eval_episodes: 10
    checkpoint_freq: 40000
  full:
    total_timesteps: 2000000
    n_envs: 2
    env_kwargs:
      friction_range: [0.6, 1.0]
      mass_scale_range: [0.9, 1.1]
      servo_gain_range: [0.8, 1.2]
      latency_ticks_range: [0, 1]
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
    warm_start: {baseline: speed_rule, steps: 20000, epochs: 30, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -1.2}
    learning_rate: 0.0001
    n_steps: 2048
    batch_size: 256
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.15
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    target_kl: 0.03
    eval_freq: 50000
    eval_episodes: 10
    checkpoint_freq: 100000
