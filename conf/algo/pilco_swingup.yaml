# Deep PILCO for a swing-up from a narrow start (the cart-pole swing-up, PILCO's benchmark): a box action, a
# saturating reward far from the start. Inherited from algo=pilco and kept on purpose: the whole episode as the
# horizon (40 steps, 4 s: the reward comes only at the end of a swing-up) and moment matching (one narrow start:
# PILCO's Gaussian per step), and its dropout 0.1 here with 200 particles: more of the model's uncertainty,
# estimated better, so a pole spun through upright over and over (the local optimum) plans worse than one caught
# there (the dropout and 100 particles chosen on seeds 0-2; 200 on seeds 0-4, the docs' Deep PILCO results). The
# rollouts add the mean network's own error on the data as their noise (noise: residual) instead of the learned
# noise, which also covers the spread of the dropout samples it was fitted beside and so counted that spread
# twice: a caught pole is then planned near what it earns. The model learns the pole's angle by its change
# (algo.angle_change, on by default for the task's declared angle), with the angle's noise on its cosine alone
# (angle_noise: cosine; along the circle it lost every catch), and the policy's force squashed by a sine
# (policy_squash: sin, PILCO's): a tanh pushed to the force's bound gave the search almost no gradient back and
# left the pole hanging for up to eight episodes. Both chosen on seeds 0-9 (more catches within 15 episodes than
# with neither). The rest are algo=pilco's values.
defaults:
  - pilco
  - _self_

name: pilco
train_episodes: 15
random_episodes: 1
model_iterations: 500
policy_iterations: 200
policy_reset: false           # warm-start the policy: a smooth controller improves episode by episode
policy_restarts: 1            # and search one fresh policy beside it
policy_input_gain: 1.0        # the task's state_scale already maps the state to about [-1, 1]
logit_bound: null
particles: 200                # 4 of 5 seeds (0-4) catch the pole within 15 episodes, 1 of 5 with 100; 1.5x the CPU
noise: residual               # the mean network's error on the data, not the learned noise (above)
angle_noise: cosine
policy_squash: sin
novelty_lengthscale: 0.0
