"""Deep Q-Learning (``algo=dqn``) driven step by step through tianshou 2.0.1's procedural API.

tianshou supplies the Q-network (``Net``), the epsilon-greedy policy (``DiscreteQLearningPolicy``), the TD update
(``tianshou.algorithm.DQN`` with Adam) and the replay buffer; the runner owns the loop, so this module only maps
the Agent protocol onto them: :meth:`DQNAgent.act` is one forward pass plus exploration noise,
:meth:`DQNAgent.observe` adds the transition and makes ``updates_per_step`` gradient updates.

Randomness: exploration uses the global ``np.random`` (tianshou's choice; the runner seeds and checkpoints it),
buffer sampling the buffer's own ``RandomState`` (seeded with the run's seed, pickled with the buffer), network
initialisation torch's global generator.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tianshou.algorithm import DQN
from tianshou.algorithm.modelfree.dqn import DiscreteQLearningPolicy
from tianshou.algorithm.optim import AdamOptimizerFactory
from tianshou.data import Batch, ReplayBuffer
from tianshou.utils.net.common import Net
from tianshou.utils.torch_utils import policy_within_training_step

from sim2real.agents.base import Action
from sim2real.agents.dqn_params import DQNParams
from sim2real.core.errors import ConfigError

#: bytes per stored transition besides the two observations: action (int64), reward (float64), three flags
_TRANSITION_OVERHEAD_BYTES = 8 + 8 + 3


class DQNAgent:
    """A tianshou DQN policy, algorithm and replay buffer behind the runner's Agent protocol."""

    def __init__(
        self, params: DQNParams, observation_space: gym.spaces.Box, action_space: gym.spaces.Discrete, seed: int
    ):
        self.params = params
        net = Net(
            state_shape=observation_space.shape,
            action_shape=int(action_space.n),
            hidden_sizes=list(params.hidden_sizes),
        )
        self.policy = DiscreteQLearningPolicy(
            model=net, action_space=action_space, eps_training=params.eps_train, eps_inference=params.eps_test
        )
        self.algorithm = DQN(
            policy=self.policy,
            optim=AdamOptimizerFactory(lr=params.lr),
            gamma=params.gamma,
            n_step_return_horizon=1,
            target_update_freq=params.target_update_freq,
            is_double=params.is_double,
            huber_loss_delta=params.huber_loss_delta,
        )
        self.buffer = ReplayBuffer(params.buffer_size, random_seed=seed)
        self.n_updates = 0
        self._losses: list[float] = []

    def act(self, obs: np.ndarray, explore: bool) -> int:
        """The Q-network's greedy action, replaced by a uniform one with probability eps_train (explore) or eps_test."""
        batch = Batch(obs=np.asarray(obs, dtype=np.float32)[None], info=Batch())
        with torch.no_grad(), policy_within_training_step(self.policy, enabled=explore):
            action_B = self.policy(batch).act
            action_B = self.policy.add_exploration_noise(action_B, batch)
        return int(action_B[0])

    def observe(
        self,
        obs: np.ndarray,
        action: Action,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        truncated: bool,
    ) -> None:
        """Store the transition, then make ``updates_per_step`` gradient updates once the buffer is warm."""
        transition = Batch(
            obs=obs,
            act=int(action),
            rew=reward,
            terminated=terminated,
            truncated=truncated,
            obs_next=next_obs,
            info=Batch(),
        )
        self.buffer.add(transition)
        if len(self.buffer) < self.params.learning_starts:
            return
        with policy_within_training_step(self.policy):
            for _ in range(self.params.updates_per_step):
                stats = self.algorithm.update(buffer=self.buffer, sample_size=self.params.batch_size)
                self._losses.append(float(stats.loss))  # type: ignore[attr-defined]  # DQN's stats have it
                self.n_updates += 1

    def end_episode(self) -> dict[str, float]:
        """DQN learns per step; reports the mean TD loss of the episode's updates."""
        losses, self._losses = self._losses, []
        return {"loss": float(np.mean(losses))} if losses else {}

    def state_dict(self) -> dict[str, Any]:
        """Weights, target network and Adam state (``algorithm``), the pickled replay buffer and counters."""
        return {
            "algorithm": self.algorithm.state_dict(),
            "buffer": pickle.dumps(self.buffer, protocol=pickle.HIGHEST_PROTOCOL),
            "n_updates": self.n_updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`'s output; ``state`` is copied, never modified (tianshou pops keys)."""
        self.algorithm.load_state_dict(copy.deepcopy(state["algorithm"]))
        self.buffer = pickle.loads(state["buffer"])
        self.n_updates = int(state["n_updates"])


def warm_up(params: DQNParams, env: gym.Env) -> None:
    """Run one act and one update on a throwaway agent so one-off costs (numba, first Adam, torch's first
    backward) are paid before the runner's clock starts. Leaves every random generator as it found it."""
    observation_space, action_space = _spaces(env)
    np_state = np.random.get_state()
    with torch.random.fork_rng(devices=[]):
        small = min(params.buffer_size, params.batch_size)  # the throwaway needs no full-size buffer
        throwaway = dataclasses.replace(params, learning_starts=1, buffer_size=small)
        agent = DQNAgent(throwaway, observation_space, action_space, seed=0)
        obs = np.zeros(observation_space.shape, dtype=np.float32)
        agent.act(obs, explore=True)
        agent.observe(obs, 0, 0.0, obs, False, False)
    np.random.set_state(np_state)


def check_buffer_memory(params: DQNParams, observation_space: gym.spaces.Box) -> None:
    """Refuse a replay buffer that would take more than half of this machine's memory (tianshou allocates it
    whole at the first transition).

    Raises:
        ConfigError: naming ``algo.buffer_size``, the bytes it needs and the machine's memory.
    """
    obs_bytes = int(np.prod(observation_space.shape)) * np.dtype(observation_space.dtype).itemsize
    needed = params.buffer_size * (2 * obs_bytes + _TRANSITION_OVERHEAD_BYTES)
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # no sysconf (Windows): nothing to compare with
        return
    if needed > memory / 2:
        raise ConfigError(
            f"algo.buffer_size = {params.buffer_size} transitions would take about {needed / 2**30:.1f} GiB, more "
            f"than half of this machine's {memory / 2**30:.1f} GiB (the paper's 400 episodes are 4000 transitions)"
        )


def _spaces(env: gym.Env) -> tuple[gym.spaces.Box, gym.spaces.Discrete]:
    """``env``'s observation and action spaces, checked to be what DQN takes.

    Raises:
        ValueError: naming the space that does not suit DQN.
    """
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(
            f"DQN needs a Discrete action space, the env has {env.action_space}: set task.discrete_actions=<n>"
        )
    if not isinstance(env.observation_space, gym.spaces.Box):
        raise ValueError(f"DQN needs a Box observation space, the env has {env.observation_space}")
    return env.observation_space, env.action_space


def make_agent(params: DQNParams, env: gym.Env, seed: int, *, task: Any = None) -> DQNAgent:
    """The DQN agent for ``env`` (Box observations, Discrete actions); torch and numpy are seeded by the runner.

    ``task`` (a task's differentiable model) is not used by a model-free learner.

    Raises:
        ValueError: the spaces do not suit DQN; ConfigError (a ValueError): the replay buffer would not fit in
            memory.
    """
    observation_space, action_space = _spaces(env)
    check_buffer_memory(params, observation_space)
    warm_up(params, env)
    return DQNAgent(params, observation_space, action_space, seed)
