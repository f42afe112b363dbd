"""Gymnasium environments of sim2real: the arena (``sim2real/Arena-v0``) and other Gymnasium tasks."""

ENV_ID = "sim2real/Arena-v0"
