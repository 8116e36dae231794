"""Gymnasium environments of the hexapod: the simulation and the real robot."""

from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.envs.real_env import RealHexapodEnv

__all__ = ["HexapodCPGEnv", "RealHexapodEnv"]
