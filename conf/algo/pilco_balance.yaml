# Deep PILCO for balancing near an equilibrium with discrete pushes and a termination (CartPole): a narrow start
# distribution that moment matching follows well, sharp action choices. The rest are algo=pilco's values.
defaults:
  - pilco
  - _self_

name: pilco
train_episodes: 10
random_episodes: 2            # the random episodes are short (about 20 steps): two give the first fit some data
dropout: 0.05
model_iterations: 500
policy_lr: 1.0e-2
policy_iterations: 150
particles: 30
horizon: 60                   # 1.2 s of 0.02 s steps: the pole falls within about 0.5 s when badly pushed
crn_steps: 50
novelty_lengthscale: 0.0      # no categorical state: no novelty prior
