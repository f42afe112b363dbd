"""Settings of Deep PILCO (``conf/algo/pilco*.yaml``); a light module (no torch) so config errors come fast."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

RELAXATIONS = ("expectation", "gumbel")
COVARIANCES = ("full", "diag")
CLASS_INPUTS = ("next_state", "transition")
EXECUTIONS = ("greedy", "sample")
OPTIMIZERS = ("adam", "cmaes")
COMPILE_MODES = ("auto", "true", "false")
START_DISTRIBUTIONS = ("observed", "gaussian", "task")


@dataclass
class PilcoParams:
    """Deep PILCO (Gal et al. 2016, with the changes of Gamboa Higuera et al. 2018).

    Every field is overridable as ``algo.<field>=...``. The defaults are tuned for the arena (``algo=pilco``);
    ``algo=pilco_control`` holds the continuous-control settings (Pendulum, CartPole).
    """

    name: str = "pilco"
    #: default of ``train.episodes`` (Deep PILCO needs few; the paper found the optimum within ~11-15 episodes)
    train_episodes: int = 30
    #: episodes of uniformly random actions before the first model fit
    random_episodes: int = 2
    #: observation indices forming the learned state; null = the task's (ArenaEnv: x, y, N_E; else all)
    observation_dims: list[int] | None = None
    #: feed categorical state dims (one-hot / predicted probabilities) into model and policy
    categorical_inputs: bool = False

    # --- dynamics model: MC-dropout BNN predicting the change of the continuous state ---
    hidden: list[int] = field(default_factory=lambda: [200, 200])
    dropout: float = 0.1  #: drop probability of every hidden unit
    weight_decay: float = 1e-4
    model_lr: float = 1e-3
    model_iterations: int = 150  #: Adam steps per model fit (warm-started across episodes)
    model_batch: int = 100
    data_episodes: int | None = None  #: fit on the last N episodes only; null = all
    min_noise_std: float = 1e-3  #: lower bound of the learned aleatoric std, normalised units
    #: what the categorical heads read: the predicted next continuous state (an observation model, as N_E
    #: depends on the position only) or the transition net's (state, action) features (plain Deep PILCO)
    class_input: str = "next_state"
    class_hidden: list[int] = field(default_factory=lambda: [64, 64])  #: observation net widths (next_state)

    # --- policy ---
    policy_hidden: list[int] = field(default_factory=lambda: [64, 64])
    policy_lr: float = 1e-2
    policy_iterations: int = 60  #: Adam steps per episode (optimizer = adam)
    policy_reset: bool = True  #: re-initialise policy and its optimiser before every update (else warm start)
    #: extra searches per episode, each from a fresh policy; the best of all (and the incumbent) on fresh noise wins
    policy_restarts: int = 0
    #: keep the previous policy when it scores higher than the newly optimised one on the refitted model
    keep_incumbent: bool = True
    logit_bound: float | None = 3.0  #: policy logits = b tanh(raw / b), keeps the softmax from saturating
    policy_input_gain: float = 5.0  #: multiplies the scaled state (about [-1, 1]) before the policy network
    execution: str = "greedy"  #: training moves: greedy (argmax) or sample from the policy
    relaxation: str = "expectation"  #: discrete actions: exact expectation over actions, or gumbel (straight-through)
    gumbel_temperature: float = 0.5

    # --- policy search ---
    #: adam: gradient ascent through the rollout; cmaes: pycma's CMA-ES on the flattened policy parameters, each
    #: generation's population evaluated as one batched rollout on common random numbers
    optimizer: str = "adam"
    cmaes_popsize: int | None = None  #: candidates per generation; null = pycma's 4 + 3 ln(n parameters)
    cmaes_sigma0: float = 0.5  #: initial step size, policy-parameter units
    cmaes_generations: int = 30  #: generations per episode (all restarts together)
    cmaes_restarts: int = 0  #: IPOP restarts (population doubled) when CMA-ES stops early
    #: threads for the policy search (torch intra-op threads while optimising, restored afterwards)
    workers: int = 1
    #: torch.compile the rollout: true, false, or auto (only where its measured speed-up repays the compile)
    compile: str = "auto"
    compile_cache: str = "outputs/torch_compile_cache"  #: persistent inductor cache (relative to the cwd)

    # --- particle evaluation ---
    particles: int = 20  #: K
    horizon: int | None = None  #: planning horizon, steps; null = the task's episode length (the only source)
    discount: float = 1.0
    #: where rollouts start: the observed resets, a Gaussian fitted to them, the task's own sampler (task);
    #: null = the task's choice (ModelTask.start)
    start_distribution: str | None = None
    moment_matching: bool = True
    covariance: str = "full"  #: full (Cholesky) or diag
    jitter: float = 1e-6  #: added to the moment-matched covariance diagonal, raw state units squared
    max_jitter_tries: int = 5  #: each retry multiplies the jitter by 10
    crn_steps: int = 50  #: M: optimiser steps (or CMA-ES generations) sharing noise, dropout masks and starts
    grad_clip: float = 1.0  #: total-norm clip of the policy gradient

    # --- exploration ---
    #: blend the categorical heads towards a uniform prior away from visited states (GP-like epistemic prior);
    #: 0 = pure Deep PILCO. Lengthscale in scaled state units (ArenaEnv: 1 m = 0.2 in x, 0.29 in y).
    novelty_lengthscale: float = 0.1
    #: visited states kept for that prior (a fixed-size store; beyond it they are merged on a grid)
    novelty_capacity: int = 256
    #: ArenaEnv: that prior's weight on N_E = target (0 = uniform over 0..slots, 1 = R-max-like optimism), the
    #: value after the decay below
    novelty_optimism: float = 0.5
    #: ArenaEnv: the optimism of the first learning episode; it decays linearly to ``novelty_optimism``
    novelty_optimism_start: float = 1.0
    #: learning episodes over which the prior decays from its start value to its final one (0 = no decay)
    novelty_decay_episodes: int = 3

    # --- warm start from another run ---
    init_from: str | None = None  #: run directory whose transitions seed the data set
    init_model: bool = False  #: also load that run's dynamics model (needs its checkpoint)

    def __post_init__(self) -> None:
        self.compile = str(self.compile).lower()
        _check(self.name == "pilco", f"algo.name = {self.name!r} must be 'pilco'")
        _check(self.train_episodes >= 1, f"algo.train_episodes = {self.train_episodes} must be at least 1")
        _check(self.random_episodes >= 1, f"algo.random_episodes = {self.random_episodes} must be at least 1")
        _check(0.0 <= self.dropout < 1.0, f"algo.dropout = {self.dropout} must lie in [0, 1)")
        for key in ("hidden", "class_hidden", "policy_hidden"):
            sizes = list(getattr(self, key))
            _check(len(sizes) >= 1 and min(sizes) >= 1, f"algo.{key} = {sizes} must be positive layer sizes")
        positive = ("policy_input_gain", "model_lr", "policy_lr", "gumbel_temperature", "grad_clip", "min_noise_std")
        for key in (*positive, "cmaes_sigma0"):
            value = getattr(self, key)
            _check(value > 0 and math.isfinite(value), f"algo.{key} = {value} must be positive and finite")
        at_least_one = ("model_iterations", "policy_iterations", "model_batch", "particles", "crn_steps")
        for key in (*at_least_one, "cmaes_generations", "workers", "novelty_capacity"):
            _check(getattr(self, key) >= 1, f"algo.{key} = {getattr(self, key)} must be at least 1")
        for key in ("cmaes_restarts", "policy_restarts"):
            _check(getattr(self, key) >= 0, f"algo.{key} = {getattr(self, key)} must be >= 0")
        _check(
            self.cmaes_popsize is None or self.cmaes_popsize >= 2,
            f"algo.cmaes_popsize = {self.cmaes_popsize} must be >= 2 or null",
        )
        _check(self.novelty_lengthscale >= 0, f"algo.novelty_lengthscale = {self.novelty_lengthscale} must be >= 0")
        _check(self.logit_bound is None or self.logit_bound > 0, f"algo.logit_bound = {self.logit_bound} must be > 0")
        for key in ("novelty_optimism", "novelty_optimism_start"):
            _check(0 <= getattr(self, key) <= 1, f"algo.{key} = {getattr(self, key)} must lie in [0, 1]")
        _check(self.novelty_decay_episodes >= 0, f"algo.novelty_decay_episodes = {self.novelty_decay_episodes} < 0")
        _check(self.weight_decay >= 0, f"algo.weight_decay = {self.weight_decay} must be non-negative")
        _check(self.jitter >= 0, f"algo.jitter = {self.jitter} must be non-negative")
        _check(self.max_jitter_tries >= 0, f"algo.max_jitter_tries = {self.max_jitter_tries} must be >= 0")
        _check(0 < self.discount <= 1, f"algo.discount = {self.discount} must lie in (0, 1]")
        _check(self.horizon is None or self.horizon >= 1, f"algo.horizon = {self.horizon} must be >= 1 or null")
        _check(
            self.data_episodes is None or self.data_episodes >= 1,
            f"algo.data_episodes = {self.data_episodes} must be >= 1 or null",
        )
        _check(self.particles >= 2, f"algo.particles = {self.particles} must be at least 2 (moment matching)")
        _choice("relaxation", self.relaxation, RELAXATIONS)
        _choice("covariance", self.covariance, COVARIANCES)
        _choice("class_input", self.class_input, CLASS_INPUTS)
        _choice("execution", self.execution, EXECUTIONS)
        _choice("optimizer", self.optimizer, OPTIMIZERS)
        _choice("compile", self.compile, COMPILE_MODES)
        if self.start_distribution is not None:
            _choice("start_distribution", self.start_distribution, START_DISTRIBUTIONS)
        _check(bool(str(self.compile_cache).strip()), "algo.compile_cache must be a directory path")
        _check(self.init_from is not None or not self.init_model, "algo.init_model = true needs algo.init_from")


def _choice(key: str, value: str, choices: tuple[str, ...]) -> None:
    _check(value in choices, f"algo.{key} = {value!r} must be one of {choices}")


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)
