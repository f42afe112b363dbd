"""The run's random generators: seeded at the start, captured into every checkpoint, restored on resume."""

from __future__ import annotations

import random
from typing import Any

import gymnasium as gym
import numpy as np


def seed_everything(seed: int) -> None:
    """Seed python's ``random``, numpy's global generator (tianshou explores with it) and torch."""
    import torch

    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def capture_rng(env: gym.Env) -> dict[str, Any]:
    """The state of every global generator and of ``env``'s ``np_random``."""
    import torch

    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "env": env.unwrapped.np_random.bit_generator.state,
    }


def restore_rng(env: gym.Env, state: dict[str, Any]) -> None:
    """Undo :func:`capture_rng`: the generators continue exactly where they were."""
    import torch

    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    generator = np.random.Generator(getattr(np.random, state["env"]["bit_generator"])())
    generator.bit_generator.state = state["env"]
    env.unwrapped.np_random = generator
