# Deep Q-Learning as the paper ran it on the real robot: two hidden layers of 16 ReLU units.
defaults:
  - dqn
  - _self_

hidden_sizes: [16, 16]
