# Cart-pole swing-up, the PILCO papers' benchmark (sim2real.envs.swingup): the pole starts hanging down; push the
# cart (Box(1) force in [-10, 10] N, steps of 0.1 s, 40 steps) to swing it up and keep it upright. Reward: the
# saturating exp(-d^2 / (2 0.25^2)) of the pole tip's distance d (m) from upright; solved when the tip stays within
# 0.2 m of upright over the last 10 steps. algo=pilco_swingup is Deep PILCO's preset for it.
name: cartpole_swingup
env_id: sim2real/CartPoleSwingUp-v0
episode_length: 40
step_s: 0.1                   # the control period: logged as exec_s
optimal_return: null          # not known in closed form (the swing-up itself takes about a second of low reward)
model: sim2real.envs.classic_control:cartpole_swingup   # the differentiable reward for model-based agents
