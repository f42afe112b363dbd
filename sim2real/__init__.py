"""sim2real: the sim-versus-real study of Deep PILCO and Deep Q-Learning on the RoboMaster arena."""

import gymnasium as gym

from sim2real.envs import ENV_ID, SWINGUP_ENV_ID

if ENV_ID not in gym.registry:  # gym.make("sim2real/Arena-v0", case="1v2", backend="twin") builds from presets
    gym.register(id=ENV_ID, entry_point="sim2real.experiment.factory:build_arena_env")
if SWINGUP_ENV_ID not in gym.registry:  # PILCO's cart-pole swing-up: 40 steps of 0.1 s
    gym.register(id=SWINGUP_ENV_ID, entry_point="sim2real.envs.swingup:CartPoleSwingUpEnv", max_episode_steps=40)

__all__ = ["ENV_ID", "SWINGUP_ENV_ID"]
__version__ = "0.1.0"
