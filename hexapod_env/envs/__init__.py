"""Gymnasium environments of the hexapod."""

from hexapod_env.envs.cpg_env import HexapodCPGEnv

__all__ = ["HexapodCPGEnv"]
