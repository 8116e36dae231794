"""Shared set-up of the test session.

torch's triton (imported lazily by torch, e.g. when stable-baselines3 loads a model)
segfaults when it is imported after an EGL context exists in the process (MuJoCo's headless
rendering, ``MUJOCO_GL=egl``); imported before, both work. The rendering tests run before
the training tests, so triton is imported first, here.
"""

try:
    import torch  # noqa: F401
    import triton  # noqa: F401
except ImportError:  # torch is optional for the tests that do not train
    pass
