# Gymnasium's CartPole-v1: keep the pole up for 500 steps of 0.02 s; Discrete(2) push left / right.
name: cartpole
env_id: CartPole-v1
episode_length: 500
step_s: 0.02                  # the env's tau: logged as exec_s
optimal_return: 500           # reward 1 per step the pole stays up
model: sim2real.envs.classic_control:cartpole   # the differentiable reward and termination for model-based agents
