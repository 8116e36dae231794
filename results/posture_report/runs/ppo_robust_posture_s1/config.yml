algo: ppo
env_id: HexapodCPG-v0
preset: robust_posture
seed: 1
hyperparams:
  total_timesteps: 320000
  n_envs: 16
  env_kwargs:
    action_mode: per_leg_posture
    height_scale: 20.0
    terrain: rough
    friction_range:
    - 0.4
    - 1.0
    mass_scale_range:
    - 0.9
    - 1.1
    servo_gain_range:
    - 0.8
    - 1.2
    latency_ticks_range:
    - 0
    - 2
    payload_fraction:
    - 0.0
    - 0.6
    push_impulse: 0.3
    push_time_range:
    - 2.0
    - 15.0
    random_failure_prob: 0.5
    random_failure_max_legs: 2
    random_failure_time_range:
    - 1.0
    - 10.0
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
    gamma: 0.95
  warm_start:
    baseline: tripod
    after_failure: damage_rule
    steps: 48000
    epochs: 60
    dagger_rounds: 2
    dagger_epochs: 20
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
  batch_size: 1024
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.15
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: 0.03
  eval_freq: 40000
  eval_episodes: 10
  checkpoint_freq: 100000
