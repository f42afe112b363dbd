# Deep PILCO for balancing near an equilibrium with discrete pushes and a termination (CartPole): a narrow start
# distribution that moment matching follows well, sharp action choices. The rest are algo=pilco's values.
defaults:
  - pilco
  - _self_

name: pilco
train_episodes: 10
dropout: 0.05
model_iterations: 500
policy_iterations: 150
particles: 30
horizon: 60                   # 1.2 s of 0.02 s steps: the pole falls within about 0.5 s when badly pushed
start_visited: 0.5            # half the start particles from visited states: the plan also covers the states a
                              # long balance reaches (without it, runner tests of 2 of seeds 0-2 fell to 258-334)
compare_starts: search        # the policies searched and kept compared on the search's own starts (half visited):
                              # chosen on seeds 0-2, whose runner tests fell from 497 / 500 to 459 / 431 when
                              # compared on 120 starts from the start distribution alone
novelty_lengthscale: 0.0      # no categorical state: no novelty prior
