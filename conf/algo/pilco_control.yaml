# Deep PILCO for continuous control with a box action from a wide start distribution (Pendulum swing-up from
# any angle): smooth dynamics, a dense reward, the task's own start sampler. The rest are algo=pilco's values.
defaults:
  - pilco
  - _self_

name: pilco
train_episodes: 20
random_episodes: 1
dropout: 0.05
model_iterations: 500         # 200 transitions per episode: more fit steps than the arena's 10
policy_iterations: 200
policy_reset: false           # warm-start the policy: a smooth controller improves episode by episode
policy_restarts: 1            # and search one fresh policy beside it: a warm start alone got stuck in 1 of 3 seeds
policy_input_gain: 1.0        # the scaled state is already about [-1, 1]
logit_bound: null
particles: 30
horizon: 60                   # 3 s of 0.05 s steps: long enough to swing up, well under the 200-step episode
moment_matching: false        # particles spread over every start angle: no single Gaussian fits them
start_visited: 0.5            # half the start particles from visited states: the 60-step plan also covers where an
                              # episode goes after 3 s (without it, runner tests from 1 of 3 seeds spun at -800)
compare_particles: 120        # the policies searched and kept compared on 120 starts from the start distribution
                              # alone (4x the search's, none visited): the comparison picks what runs next
novelty_lengthscale: 0.0      # a dense reward on continuous states needs no novelty prior
angle_change: false           # the cosine's and sine's own changes: the angle's change (algo=pilco_swingup's)
                              # tied on seeds 0-2 and left three held-out starts hanging (the docs' results)
