# Deep Q-Learning as the paper ran it on the real robot: two hidden layers of 16 ReLU units.
defaults:
  - dqn
  - _self_

name: dqn
train_episodes: 400           # the default of train.episodes for this algorithm
hidden_sizes: [16, 16]
