"""SANGO reward, Gymnasium env, PPO training/evaluation, the policy node and the CLI.

Importing this package registers ``sango/COG-v0`` and ``sango/MOSANG-v0``.
"""

from .env import SangoEnv, register_envs

register_envs()

__all__ = ["SangoEnv", "register_envs"]
