"""Gymnasium environments of sim2real."""

import gymnasium as gym

ENV_ID = "sim2real/Arena-v0"


def register() -> None:
    """Register ``sim2real/Arena-v0`` (kwargs: case, arena, backend, detection, episode_length)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="sim2real.envs.arena_env:ArenaEnv")
