# PPO hyperparameters, keyed by env id and then by preset (rl-baselines3-zoo style: nothing
# of this is hard-coded in train/). Every run writes the resolved set to its config.yml.
#
#   n_envs           envs of the native vector env (train/vec_env.py; all cores in one process)
#   env_kwargs       keyword arguments of the env (see the class docstring)
#   normalize        VecNormalize arguments
#   warm_start       behaviour cloning of a baseline before RL (train/warm_start.py); null: none.
#                    The paper's uncalibrated speed rule, as in the runs docs/results.md reports;
#                    "speed_rule" is the calibrated one (python/hexapod_env/baselines.py).
#                    after_failure: the teacher's baseline once a leg has failed;
#                    dagger_rounds, dagger_epochs: DAgger rounds after the cloning
#   policy_kwargs    net_arch, activation_fn (tanh | relu), log_std_init
#   eval_*           EvalCallback; checkpoint_freq: CheckpointCallback (env steps)
#   everything else  the algorithm's keyword arguments
HexapodCPG-v0:
  quick:
    # 16 envs x 256 steps per update (4096 samples, as 2 x 2048): the same learning per env
    # step as 2 envs in 0.66 of the wall time (results/n_envs_study); the gain buys 300 000
    # env steps in about the time 180 000 took on 2 envs.
    total_timesteps: 300000
    n_envs: 16
    env_kwargs: {action_mode: shared}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.95}
    warm_start: {baseline: speed_rule_uncalibrated, steps: 16000, epochs: 100, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -1.6}
    learning_rate: 0.0001
    n_steps: 256
    batch_size: 512
    n_epochs: 10
    # The policy decides every 0.1 s and the task command changes every 5 s: a 2 s horizon
    # (gamma 0.95) keeps the returns' variance down; the CPG answers within about a second.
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
  quick_tripod:
    # The ablation of the quick preset: the same observation, reward and budget, the gait
    # locked to the tripod (gait_hysteresis 2: scores lie in [-1, 1], so no score ever
    # beats the tripod's by more), and the same teacher (its gait scores go unheeded). What
    # the quick policy gains over it is what gait selection adds.
    total_timesteps: 300000
    n_envs: 16
    env_kwargs: {action_mode: shared, gait_hysteresis: 2.0}
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.95}
    warm_start: {baseline: speed_rule_uncalibrated, steps: 16000, epochs: 100, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -1.6}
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
  full:
    # A long run: 5 M env steps, 16 envs x 256 steps per update. Its speed alone on this
    # project's 2-core machine: results/bench_train/full_reduced (docs/training.md); on a
    # Ray cluster with --env-workers, see docs/cluster.md.
    total_timesteps: 5000000
    n_envs: 16
    env_kwargs:
      friction_range: [0.6, 1.0]
      mass_scale_range: [0.9, 1.1]
      servo_gain_range: [0.8, 1.2]
      latency_ticks_range: [0, 1]
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
    warm_start: {baseline: speed_rule_uncalibrated, steps: 20000, epochs: 30, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -1.2}
    learning_rate: 0.0001
    n_steps: 256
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
  robust:
    # Leg failures, pushes, payload, low friction, rough ground and servo spread, all drawn
    # per episode; per-leg actions, so the policy can change the step of the legs that
    # still work; only what the robot senses (no privileged block). 16 envs in the native
    # vector env (train/vec_env.py), 4096 env steps per update. height_scale 20 /m (core
    # default 100): a body resting on two failed legs sinks by up to 8 cm, and at 100 /m its
    # stability penalty (up to 0.2 · 64 per step) would outweigh every tracking reward, so
    # that falling over would pay more than walking on; at 20 /m it stays below 0.6 per step.
    total_timesteps: 320000
    n_envs: 16
    env_kwargs:
      action_mode: per_leg
      height_scale: 20.0
      terrain: rough
      friction_range: [0.4, 1.0]
      mass_scale_range: [0.9, 1.1]
      servo_gain_range: [0.8, 1.2]
      latency_ticks_range: [0, 2]
      payload_fraction: [0.0, 0.6]
      push_impulse: 0.3
      push_time_range: [2.0, 15.0]
      random_failure_prob: 0.5
      random_failure_max_legs: 2
      random_failure_time_range: [1.0, 10.0]
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.95}
    # The failure-aware teacher (train/warm_start.py): the oracle's gaits on validation seeds
    # under this preset's reward, the calibrated tripod while every leg works (flat) and the
    # calibrated tetrapod once one has failed (leg_failure, leg_disabled); then two DAgger
    # rounds, so that the policy also learns from the states its own late switches lead to.
    warm_start: {baseline: tripod, after_failure: tetrapod, steps: 48000, epochs: 60, dagger_rounds: 2, dagger_epochs: 20, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -1.6}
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
  robust_tripod:
    # The ablation of the robust preset: the same observation, reward, budget and
    # training distribution, the gait locked to the tripod (gait_hysteresis 2: scores lie
    # in [-1, 1], so no score ever beats the tripod's by more), and the same teacher (its
    # gait scores go unheeded). It learns to modulate step, direction, turn and frequency
    # without selecting a gait; what the robust policy gains over it is what gait
    # selection adds.
    total_timesteps: 320000
    n_envs: 16
    env_kwargs:
      action_mode: per_leg
      gait_hysteresis: 2.0
      height_scale: 20.0
      terrain: rough
      friction_range: [0.4, 1.0]
      mass_scale_range: [0.9, 1.1]
      servo_gain_range: [0.8, 1.2]
      latency_ticks_range: [0, 2]
      payload_fraction: [0.0, 0.6]
      push_impulse: 0.3
      push_time_range: [2.0, 15.0]
      random_failure_prob: 0.5
      random_failure_max_legs: 2
      random_failure_time_range: [1.0, 10.0]
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.95}
    warm_start: {baseline: tripod, after_failure: tetrapod, steps: 48000, epochs: 60, dagger_rounds: 2, dagger_epochs: 20, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -1.6}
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
  robust_posture:
    # The robust preset with the posture actions (action_mode per_leg_posture: the four-leg
    # gait and the posture block, hexapod_core::action) and a teacher that uses them: after
    # a failure the damage rule's adaptation of the calibrated gait to the lost legs
    # (after_failure: damage_rule, train/warm_start.py), told which legs by the env. The same
    # observation, reward, budget and training distribution as robust, so the difference
    # between the two is what the posture actions add.
    total_timesteps: 320000
    n_envs: 16
    env_kwargs:
      action_mode: per_leg_posture
      height_scale: 20.0
      terrain: rough
      friction_range: [0.4, 1.0]
      mass_scale_range: [0.9, 1.1]
      servo_gain_range: [0.8, 1.2]
      latency_ticks_range: [0, 2]
      payload_fraction: [0.0, 0.6]
      push_impulse: 0.3
      push_time_range: [2.0, 15.0]
      random_failure_prob: 0.5
      random_failure_max_legs: 2
      random_failure_time_range: [1.0, 10.0]
    normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.95}
    warm_start: {baseline: tripod, after_failure: damage_rule, steps: 48000, epochs: 60, dagger_rounds: 2, dagger_epochs: 20, noise: 0.25, learning_rate: 0.001}
    policy: MlpPolicy
    policy_kwargs: {net_arch: {pi: [64, 64], vf: [64, 64]}, activation_fn: tanh, log_std_init: -1.6}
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
