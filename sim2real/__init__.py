"""sim2real: the sim-versus-real study of Deep PILCO and Deep Q-Learning on the RoboMaster arena."""

from sim2real.envs import ENV_ID, register

register()

__all__ = ["ENV_ID"]
__version__ = "0.1.0"
