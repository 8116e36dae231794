"""The ground under the robot: flat, a seeded rough heightfield, or a slope, and the body's
height above it."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]
#: Terrains the env knows.
TERRAINS = ("flat", "rough", "slope")
#: Cells per side of the rough heightfield, and the width of its blur [cells].
ROUGH_CELLS = 96
ROUGH_BLUR = 5
#: Half-size of the rough heightfield [m] and its base thickness [m].
ROUGH_HALF_SIZE_M = 2.0
ROUGH_BASE_M = 0.01
#: Friction of the rough ground (sliding, torsional, rolling), as the flat floor's.
ROUGH_FRICTION = (0.8, 0.02, 0.001)


def model_path() -> Path:
    """The scene file: ``mjcf/`` next to the package when installed from a wheel
    (``site-packages/mjcf/``), else the repository's ``mjcf/`` (the package's source is
    ``python/hexapod_env/``, as an editable install runs it)."""
    package = Path(__file__).resolve().parent.parent
    installed, source = package.parent / "mjcf", package.parent.parent / "mjcf"
    for candidate in (installed / "scene.xml", source / "scene.xml"):
        if candidate.exists():
            return candidate
    raise FileNotFoundError(f"mjcf/scene.xml not found in {installed} or {source}")


def rough_field(rng: np.random.Generator, n: int = ROUGH_CELLS) -> Array:
    """Smooth bumps: white noise blurred over ``ROUGH_BLUR`` cells, normalised to [0, 1]."""
    z = rng.random((n, n))
    kernel = np.ones(ROUGH_BLUR) / ROUGH_BLUR
    for axis in (0, 1):
        z = np.apply_along_axis(lambda r: np.convolve(r, kernel, mode="same"), axis, z)
    return (z - z.min()) / max(float(z.max() - z.min()), 1e-9)


def build_model(terrain: str, slope_deg: float, rough_height: float) -> mujoco.MjModel:
    """The scene with the chosen terrain: flat, a rough heightfield (seeded with 0 here; the
    env draws a new one every episode) or a floor tilted by ``slope_deg`` about y."""
    if terrain not in TERRAINS:
        raise ValueError(f"terrain = {terrain!r}: expected 'flat', 'rough' or 'slope'")
    spec = mujoco.MjSpec.from_file(str(model_path()))
    if terrain == "slope":
        half = math.radians(slope_deg) / 2
        spec.geom("floor").quat = [math.cos(half), 0.0, math.sin(half), 0.0]
    elif terrain == "rough":
        z = rough_field(np.random.default_rng(0))
        hf = spec.add_hfield()
        hf.name = "rough"
        hf.nrow = hf.ncol = z.shape[0]
        hf.size = [ROUGH_HALF_SIZE_M, ROUGH_HALF_SIZE_M, rough_height, ROUGH_BASE_M]
        hf.userdata = z.ravel().tolist()
        floor = spec.geom("floor")
        floor.conaffinity = 0
        floor.contype = 0
        floor.pos = [0.0, 0.0, -rough_height]  # out of sight under the bumps
        g = spec.worldbody.add_geom()
        g.name = "rough_ground"
        g.type = mujoco.mjtGeom.mjGEOM_HFIELD
        g.hfieldname = "rough"
        g.pos = [0.0, 0.0, -rough_height / 2]
        g.friction = list(ROUGH_FRICTION)
    return spec.compile()


def slope_tan(terrain: str, slope_deg: float) -> float:
    """Tangent of the floor's tilt about y: the body's height above a floor tilted through
    the origin is ``z + x · slope_tan`` (0 on flat and rough ground, whose bumps are centred
    on 0)."""
    return math.tan(math.radians(slope_deg)) if terrain == "slope" else 0.0
