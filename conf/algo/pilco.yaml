# Deep PILCO (Gal et al. 2016 with the changes of Gamboa Higuera et al. 2018), tuned for the arena: use it for
# grid moves with a sparse categorical reward (N_E = target). Continuous control: algo=pilco_control.
# Every value is overridable as algo.<key>=...; the schema and its checks are sim2real/agents/pilco/params.py.
defaults:
  - /schema/algo/pilco@_here_
  - _self_

name: pilco
train_episodes: 30            # the default of train.episodes for this algorithm
random_episodes: 2            # episodes of uniformly random moves before the first model fit
observation_dims: null        # observation indices of the learned state; null = ArenaEnv default [x, y, N_E]
categorical_inputs: false     # feed N_E (one-hot / predicted probabilities) into model and policy

# Dynamics: MC-dropout BNN, 2 x 200 ReLU, predicting the change of x, y (normalised) and N_E (categorical head)
hidden: [200, 200]
dropout: 0.1                  # drop probability per hidden unit
weight_decay: 1.0e-4
model_lr: 1.0e-3
model_iterations: 150         # Adam steps per episode, warm-started model
model_batch: 100
data_episodes: null           # fit on the last N episodes only; null = all
min_noise_std: 1.0e-3         # lower bound of the learned noise std (normalised units)
class_input: next_state       # N_E head reads the predicted next x, y (observation model), or transition (state, action)
class_hidden: [64, 64]        # widths of that observation net (ReLU, same dropout)

# Policy: tanh MLP, state -> distribution over the 4 moves
policy_hidden: [64, 64]
policy_lr: 1.0e-2
policy_iterations: 60         # Adam steps per episode
policy_reset: true            # fresh policy before every update (a warm-started softmax saturates and stops moving)
policy_restarts: 0            # extra searches from fresh policies per episode; the best (or the incumbent) wins
keep_incumbent: true          # keep the previous policy when it scores higher on the refitted model
logit_bound: 3.0              # logits = b tanh(raw / b): no action probability falls below ~0.25 %
policy_input_gain: 5.0        # scaled state x 5 before the policy net: 1 m ~ 1 unit, sharp per-cell decisions
execution: greedy             # training moves: greedy or sample
relaxation: expectation       # exact expectation over the moves, or gumbel (straight-through, pre-drawn noise)
gumbel_temperature: 0.5

# Policy search: adam (gradients through the rollout) or cmaes (pycma, the whole population as one batched rollout)
optimizer: adam
cmaes_popsize: null           # null: pycma's 4 + 3 ln(n parameters)
cmaes_sigma0: 0.5
cmaes_generations: 30         # per episode, restarts included
cmaes_restarts: 0             # IPOP restarts (population x 2) when CMA-ES stops early
workers: 1                    # torch threads during the policy search (restored afterwards)
compile: auto                 # torch.compile the rollout: auto (when an episode has >= 500 rollout steps), true, false
compile_cache: outputs/torch_compile_cache   # inductor's persistent cache: only the first run compiles cold

# Particle evaluation
particles: 20                 # K
horizon: null                 # planning horizon; null = the task's episode length (10)
discount: 1.0
start_distribution: null      # observed | gaussian | task; null = the task's choice (arena: observed starts)
moment_matching: true
covariance: full              # full (Cholesky) or diag
jitter: 1.0e-6                # m^2 on the covariance diagonal
max_jitter_tries: 5           # each retry multiplies the jitter by 10
crn_steps: 50                 # M: optimiser steps sharing noise, masks and start particles
grad_clip: 1.0                # total-norm clip of the policy gradient

# Warm start from an earlier run: its checkpoint (data set, optionally the model) or steps.csv (train rows)
init_from: null
init_model: false

# Exploration: away from visited states the N_E probabilities revert to a uniform prior, like a GP's posterior
# (MC dropout alone extrapolates confidently and never explores this sparse reward). 0 = pure Deep PILCO.
novelty_lengthscale: 0.1      # scaled state units (x: 1 m = 0.2, y: 1 m = 0.29)
novelty_capacity: 256         # visited states kept (fixed size: exact until full, then merged on a grid)
novelty_optimism: 0.5         # the prior's extra weight on N_E = target (0: uniform over 0..3, 1: R-max-like)
novelty_optimism_start: 1.0   # optimism of the first learning episode, decaying linearly to novelty_optimism
novelty_decay_episodes: 3     # learning episodes of that decay (0: novelty_optimism throughout)
