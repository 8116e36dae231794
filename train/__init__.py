"""Training, evaluation and export of gait-selection policies (stable-baselines3).

- ``python -m train.train --algo ppo --preset quick --seed 0 --out runs/NAME``
- ``python -m train.evaluate --run runs/NAME --out runs/NAME/report``
- ``python -m train.export --run runs/NAME --out runs/NAME/policy.safetensors``

Hyperparameters live only in ``train/hyperparams/{ppo,sac}.yml``, keyed by env id and preset.
"""
