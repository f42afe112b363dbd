"""Settings of Deep Q-Learning (``conf/algo/dqn.yaml``); a light module (no torch) so config errors come fast."""

from __future__ import annotations

from dataclasses import dataclass, field

from sim2real.core.checks import at_least, at_most, non_negative, positive, require, within

#: largest learning rate accepted: Adam moves each weight by about lr per step, and far larger steps overflow
MAX_LEARNING_RATE = 1.0


@dataclass
class DQNParams:
    """Deep Q-Learning (Mnih et al. 2015) through tianshou 2.0.1, the paper's settings by default.

    Every field is overridable as ``algo.<field>=...``.
    """

    name: str = "dqn"  #: the algorithm (every DQL preset: ``dqn``); the CSV ``algo`` column
    #: default of ``train.episodes`` for this algorithm (the paper stopped its real-robot DQL runs after 400)
    train_episodes: int = 400
    #: hidden layer widths of the Q-network (ReLU); the paper: [128, 128] in simulation, [16, 16] on the robot
    hidden_sizes: list[int] = field(default_factory=lambda: [128, 128])
    eps_train: float = 0.1  #: epsilon-greedy exploration probability while training
    eps_test: float = 0.0  #: exploration probability in test episodes (0: greedy)
    lr: float = 1e-3  #: Adam learning rate
    gamma: float = 0.9  #: discount factor
    buffer_size: int = 20000  #: replay buffer capacity, transitions
    batch_size: int = 64  #: transitions sampled (with replacement while the buffer is small) per update
    updates_per_step: int = 1  #: gradient updates per environment step
    learning_starts: int = 1  #: transitions in the buffer before the first update
    target_update_freq: int = 0  #: updates between target-network syncs; 0 = no target network (plain DQN)
    is_double: bool = False  #: Double DQN (only meaningful with a target network)
    huber_loss_delta: float | None = None  #: null: MSE TD loss; a number: Huber loss with this delta

    def __post_init__(self) -> None:
        require(self.name == "dqn", f"algo.name = {self.name!r} must be 'dqn' for these parameters")
        at_least("algo.train_episodes", self.train_episodes, 1)
        require(
            bool(self.hidden_sizes) and min(self.hidden_sizes) >= 1,
            f"algo.hidden_sizes = {list(self.hidden_sizes)} must be positive layer widths",
        )
        for key in ("eps_train", "eps_test", "gamma"):
            within(f"algo.{key}", getattr(self, key), 0.0, 1.0)
        positive("algo.lr", self.lr)
        at_most("algo.lr", self.lr, MAX_LEARNING_RATE, why="larger Adam steps overflow the float32 weights")
        for key in ("buffer_size", "batch_size", "learning_starts"):
            at_least(f"algo.{key}", getattr(self, key), 1)
        for key in ("updates_per_step", "target_update_freq"):
            non_negative(f"algo.{key}", getattr(self, key))
        positive("algo.huber_loss_delta", self.huber_loss_delta, optional=True)
