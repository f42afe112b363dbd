# Gymnasium's Pendulum-v1: swing the pendulum up and hold it; Box(1) torque in [-2, 2] N m, steps of 0.05 s.
# algo=pilco_control is Deep PILCO's preset for it; algo=dqn needs task.discrete_actions=N (e.g. 5).
name: pendulum
env_id: Pendulum-v1
episode_length: 200
step_s: 0.05                  # the env's dt: logged as exec_s, so minutes are minutes of pendulum time
model: sim2real.envs.classic_control:pendulum   # the differentiable reward for model-based agents
