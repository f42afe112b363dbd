"""Gymnasium environments of sim2real: the arena (``sim2real/Arena-v0``), PILCO's cart-pole swing-up
(``sim2real/CartPoleSwingUp-v0``) and other Gymnasium tasks."""

ENV_ID = "sim2real/Arena-v0"
SWINGUP_ENV_ID = "sim2real/CartPoleSwingUp-v0"
