"""Settings of Deep PILCO (``conf/algo/pilco*.yaml``); a light module (no torch) so config errors come fast."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from sim2real.core.checks import as_choice, at_least, at_most, non_negative, one_of, positive, require, within


class Relaxation(StrEnum):
    """How a rollout treats discrete actions: the exact expectation over them, or Gumbel-softmax samples."""

    expectation = "expectation"
    gumbel = "gumbel"


class Covariance(StrEnum):
    """Moment matching's particle covariance: full (Cholesky) or diagonal."""

    full = "full"
    diag = "diag"


class PolicyFeatures(StrEnum):
    """What the policy computes from its input: tanh MLP layers, or Gaussian radial basis functions (PILCO's)."""

    mlp = "mlp"
    rbf = "rbf"


class PolicySquash(StrEnum):
    """How a box action is kept within its bounds: tanh, or sin (PILCO's; no flat plateau at the bounds)."""

    tanh = "tanh"
    sin = "sin"


class AngleNoise(StrEnum):
    """Where the rollouts put an angle's noise: nowhere, or on its cosine alone."""

    none = "none"
    cosine = "cosine"


class ClassInput(StrEnum):
    """What the categorical heads read: the predicted next state, or the transition net's features."""

    next_state = "next_state"
    transition = "transition"


class ClassEstimate(StrEnum):
    """Class probabilities near the data: the network's categorical heads, or the kernel-weighted observed classes."""

    model = "model"
    kernel = "kernel"


class NoiseEstimate(StrEnum):
    """The aleatoric noise a rollout adds each step: the std learned with the model's NLL, or the mean network's
    residual on the data."""

    learned = "learned"
    residual = "residual"


class Execution(StrEnum):
    """Training moves: the policy's most likely action, or a sample from it."""

    greedy = "greedy"
    sample = "sample"


class Optimizer(StrEnum):
    """Policy search: gradient ascent through the rollout, or pycma's CMA-ES."""

    adam = "adam"
    cmaes = "cmaes"


class CompareStarts(StrEnum):
    """Where the comparison of searched and kept policies starts its particles: the start distribution only, or
    the search's own mix (``start_visited`` of them visited states)."""

    distribution = "distribution"
    search = "search"


class StartDistribution(StrEnum):
    """Where planned rollouts start: observed resets, a Gaussian fitted to them, or the task's own sampler."""

    observed = "observed"
    gaussian = "gaussian"
    task = "task"


#: largest learning rate accepted (model and policy): Adam moves each weight by about lr per step
MAX_LEARNING_RATE = 1.0
#: ``algo.compile`` (a string, as YAML reads ``true`` / ``false`` as booleans)
COMPILE_MODES = ("auto", "true", "false")
#: the fields each range rule applies to
_AT_LEAST_ONE = (
    *("train_episodes", "random_episodes", "model_iterations", "policy_iterations", "model_batch"),
    *("crn_steps", "cmaes_generations", "workers", "novelty_capacity", "policy_bases"),
)
_POSITIVE = (
    "policy_input_gain",
    "model_lr",
    "policy_lr",
    "gumbel_temperature",
    "grad_clip",
    "min_noise_std",
    "cmaes_sigma0",
)
_NON_NEGATIVE = (
    *("cmaes_restarts", "policy_restarts", "novelty_decay_episodes", "max_jitter_tries"),
    *("novelty_lengthscale", "weight_decay", "jitter"),
)


@dataclass
class PilcoParams:
    """Deep PILCO (Gal et al. 2016, with the changes of Gamboa Higuera et al. 2018).

    Every field is overridable as ``algo.<field>=...``. The defaults are tuned for the arena (``algo=pilco``);
    ``algo=pilco_control`` holds the continuous-control settings (Pendulum, CartPole).
    """

    name: str = "pilco"  #: the algorithm (every Deep PILCO preset: ``pilco``); the CSV ``algo`` column
    #: default of ``train.episodes`` (Deep PILCO needs few; the paper found the optimum within ~11-15 episodes)
    train_episodes: int = 30
    #: episodes of uniformly random actions before the first model fit
    random_episodes: int = 2
    #: observation indices forming the learned state; null = the task's (ArenaEnv: x, y, N_E; else all)
    observation_dims: list[int] | None = None
    #: feed categorical state dims (one-hot / predicted probabilities) into model and policy
    categorical_inputs: bool = False

    # --- dynamics model: MC-dropout BNN predicting the change of the continuous state ---
    hidden: list[int] = field(default_factory=lambda: [200, 200])  #: dynamics net hidden widths (ReLU)
    dropout: float = 0.1  #: drop probability of every hidden unit
    weight_decay: float = 1e-4  #: the dynamics nets' Adam weight decay (L2)
    model_lr: float = 1e-3  #: the dynamics nets' Adam learning rate
    model_iterations: int = 150  #: Adam steps per model fit (warm-started across episodes)
    model_batch: int = 100  #: transitions per model-fit step
    data_episodes: int | None = None  #: fit on the last N episodes only; null = all
    min_noise_std: float = 1e-3  #: lower bound of the learned aleatoric std, normalised units
    #: the aleatoric noise the rollouts add each step: ``learned`` (the std fitted with the NLL, beside the
    #: dropout samples, so it also covers their spread) or ``residual`` (the mean network's RMS error on the data)
    noise: NoiseEstimate = NoiseEstimate.learned
    #: what the categorical heads read: the predicted next continuous state (an observation model, as N_E
    #: depends on the position only) or the transition net's (state, action) features (plain Deep PILCO)
    class_input: ClassInput = ClassInput.next_state
    class_hidden: list[int] = field(default_factory=lambda: [64, 64])  #: observation net widths (next_state)
    #: an angle the task observes as its cosine and sine (``TaskModel.angles``): learn its change (rad) and turn
    #: the planned state by it, so predictions stay on the unit circle; false: the cosine's and sine's changes as
    #: two separate dims (no effect on a task without angles, e.g. the arena)
    angle_change: bool = True
    #: with ``angle_change``, the angle's own noise in the rollouts: ``none`` (its angular velocity's noise moves it)
    #: or ``cosine`` (its variance on the cosine alone: radial at upright and hanging down, a turn mid-swing)
    angle_noise: AngleNoise = AngleNoise.none

    #: a predicted move that ends where the task says the system cannot be (``TaskModel.feasible``; the arena:
    #: off its map's free cells) leaves the state where it was, as the arena's backends do
    known_feasible: bool = True

    # --- policy ---
    #: the policy's features: ``mlp`` (tanh layers of ``policy_hidden``) or ``rbf`` (``policy_bases`` Gaussian
    #: bases with learned centres and one learned lengthscale per input, then a linear layer: PILCO's policy)
    policy_features: PolicyFeatures = PolicyFeatures.mlp
    policy_hidden: list[int] = field(default_factory=lambda: [64, 64])  #: policy net hidden widths (tanh)
    policy_bases: int = 50  #: radial basis functions of ``policy_features: rbf``
    #: a box action = centre + half range x squash(output): ``tanh``, or ``sin`` (PILCO's): periodic, so a policy
    #: pushed to a bound keeps a gradient back (tanh's vanishes there, and such a policy can stay at the bound)
    policy_squash: PolicySquash = PolicySquash.tanh
    policy_lr: float = 1e-2  #: the policy's Adam learning rate (optimizer = adam)
    policy_iterations: int = 60  #: Adam steps per episode (optimizer = adam)
    policy_reset: bool = True  #: re-initialise policy and its optimiser before every update (else warm start)
    #: extra searches per episode, each from a fresh policy; the best of all (and the incumbent) on fresh noise wins
    policy_restarts: int = 0
    #: keep the previous policy when it scores higher than the newly optimised one on the refitted model
    keep_incumbent: bool = True
    #: where that comparison's start particles come from: ``distribution`` (the start distribution only, never
    #: visited states: where an episode and its test begin) or ``search`` (the search's own draw, with its
    #: ``start_visited`` share of visited states; K particles)
    compare_starts: CompareStarts = CompareStarts.distribution
    #: start particles of the comparison with ``compare_starts: distribution``; null = ``particles``
    compare_particles: int | None = None
    logit_bound: float | None = 3.0  #: policy logits = b tanh(raw / b), keeps the softmax from saturating
    policy_input_gain: float = 5.0  #: multiplies the scaled state (about [-1, 1]) before the policy network
    execution: Execution = Execution.greedy  #: training moves: greedy (argmax) or sample from the policy
    #: discrete actions: exact expectation over actions, or gumbel (straight-through)
    relaxation: Relaxation = Relaxation.expectation
    gumbel_temperature: float = 0.5  #: temperature of the Gumbel-softmax samples (relaxation = gumbel)

    # --- policy search ---
    #: adam: gradient ascent through the rollout; cmaes: pycma's CMA-ES on the flattened policy parameters, each
    #: generation's population evaluated as one batched rollout on common random numbers
    optimizer: Optimizer = Optimizer.adam
    cmaes_popsize: int | None = None  #: candidates per generation; null = pycma's 4 + 3 ln(n parameters)
    cmaes_sigma0: float = 0.5  #: initial step size, policy-parameter units
    cmaes_generations: int = 30  #: generations per episode (all restarts together)
    cmaes_restarts: int = 0  #: IPOP restarts (population doubled) when CMA-ES stops early
    #: threads for the policy search (torch intra-op threads while optimising, restored afterwards)
    workers: int = 1
    #: torch.compile the rollout: true, false, or auto (only where its measured speed-up repays the compile)
    compile: str = "auto"
    #: where torch.compile keeps what it compiled, for later runs; null = the per-user cache dir,
    #: ``$XDG_CACHE_HOME/sim2real/torch_compile`` (else ``~/.cache/sim2real/torch_compile``)
    compile_cache: str | None = None

    # --- particle evaluation ---
    particles: int = 20  #: K
    horizon: int | None = None  #: planning horizon, steps; null = the task's episode length (the only source)
    discount: float = 1.0  #: per-step discount of the predicted reward, in (0, 1]
    #: where rollouts start: the observed resets, a Gaussian fitted to them, the task's own sampler (task);
    #: null = the task's choice (TaskModel.start)
    start_distribution: StartDistribution | None = None
    #: fraction of the K start particles drawn from the states visited in the data (any step of any episode)
    #: instead of the start distribution: with a horizon shorter than the episode, the policy is then also
    #: optimised where episodes go after the horizon (0 = the start distribution only, PILCO's objective)
    start_visited: float = 0.0
    #: refit the particles to one Gaussian every step (PILCO's choice); false keeps per-particle Gaussians
    moment_matching: bool = True
    covariance: Covariance = Covariance.full  #: full (Cholesky) or diag
    jitter: float = 1e-6  #: added to the moment-matched covariance diagonal, raw state units squared
    max_jitter_tries: int = 5  #: each retry multiplies the jitter by 10
    crn_steps: int = 50  #: M: optimiser steps (or CMA-ES generations) sharing noise, dropout masks and starts
    grad_clip: float = 1.0  #: total-norm clip of the policy gradient

    # --- exploration ---
    #: blend the categorical heads towards a uniform prior away from visited states (GP-like epistemic prior);
    #: 0 = pure Deep PILCO. Lengthscale in scaled state units (ArenaEnv: 1 m = 0.2 in x, 0.29 in y).
    novelty_lengthscale: float = 0.1
    #: the class probabilities the reward sees near the data: the classes observed at the visited states,
    #: kernel-weighted with ``novelty_lengthscale`` (kernel: exact where seen, as a GP's posterior mean is), or
    #: the network's class heads (model: plain Deep PILCO; also what kernel falls back to without the prior)
    class_estimate: ClassEstimate = ClassEstimate.kernel
    #: kernel: what an observation counts per episode of age (1 = all alike; below 1 newer data outweigh older at
    #: the same place: 0.5 for a fine-tune, whose own episodes should outweigh its source's simulated ones)
    class_decay: float = 1.0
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
        self.class_input = as_choice("algo.class_input", self.class_input, ClassInput)
        self.execution = as_choice("algo.execution", self.execution, Execution)
        self.class_estimate = as_choice("algo.class_estimate", self.class_estimate, ClassEstimate)
        self.relaxation = as_choice("algo.relaxation", self.relaxation, Relaxation)
        self.noise = as_choice("algo.noise", self.noise, NoiseEstimate)
        self.optimizer = as_choice("algo.optimizer", self.optimizer, Optimizer)
        self.covariance = as_choice("algo.covariance", self.covariance, Covariance)
        self.policy_features = as_choice("algo.policy_features", self.policy_features, PolicyFeatures)
        self.policy_squash = as_choice("algo.policy_squash", self.policy_squash, PolicySquash)
        self.angle_noise = as_choice("algo.angle_noise", self.angle_noise, AngleNoise)
        self.compare_starts = as_choice("algo.compare_starts", self.compare_starts, CompareStarts)
        if self.start_distribution is not None:
            self.start_distribution = as_choice("algo.start_distribution", self.start_distribution, StartDistribution)
        one_of("algo.name", self.name, ["pilco"])
        for key in _AT_LEAST_ONE:
            at_least(f"algo.{key}", getattr(self, key), 1)
        at_least("algo.particles", self.particles, 2)  # moment matching needs two
        within("algo.dropout", self.dropout, 0.0, 1.0, open_high=True)
        for key in ("hidden", "class_hidden", "policy_hidden"):
            sizes = list(getattr(self, key))
            require(len(sizes) >= 1 and min(sizes) >= 1, f"algo.{key} = {sizes} must be positive layer sizes")
        for key in _POSITIVE:
            positive(f"algo.{key}", getattr(self, key))
        for key in ("model_lr", "policy_lr"):
            at_most(f"algo.{key}", getattr(self, key), MAX_LEARNING_RATE, why="larger Adam steps overflow the weights")
        positive("algo.logit_bound", self.logit_bound, optional=True)
        at_least("algo.cmaes_popsize", self.cmaes_popsize, 2, optional=True)
        at_least("algo.horizon", self.horizon, 1, optional=True)
        at_least("algo.compare_particles", self.compare_particles, 1, optional=True)
        at_least("algo.data_episodes", self.data_episodes, 1, optional=True)
        for key in _NON_NEGATIVE:
            non_negative(f"algo.{key}", getattr(self, key))
        within("algo.class_decay", self.class_decay, 0.0, 1.0, open_low=True)
        for key in ("novelty_optimism", "novelty_optimism_start"):
            within(f"algo.{key}", getattr(self, key), 0.0, 1.0)
        within("algo.discount", self.discount, 0.0, 1.0, open_low=True)
        within("algo.start_visited", self.start_visited, 0.0, 1.0)
        one_of("algo.compile", self.compile, COMPILE_MODES)
        require(
            self.compile_cache is None or bool(str(self.compile_cache).strip()),
            "algo.compile_cache must be a directory path (or null: the per-user cache dir)",
        )
        require(self.init_from is not None or not self.init_model, "algo.init_model = true needs algo.init_from")
