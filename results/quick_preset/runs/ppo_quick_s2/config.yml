algo: ppo
env_id: HexapodCPG-v0
preset: quick
seed: 2
hyperparams:
  total_timesteps: 300000
  n_envs: 16
  env_kwargs:
    action_mode: shared
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
    gamma: 0.95
  warm_start:
    baseline: speed_rule_uncalibrated
    steps: 16000
    epochs: 100
    noise: 0.25
    learning_rate: 0.001
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    activation_fn: tanh
    log_std_init: -1.6
  learning_rate: 0.0001
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.15
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: 0.03
  eval_freq: 20000
  eval_episodes: 10
  checkpoint_freq: 40000
