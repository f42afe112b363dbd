# Deep Q-Learning through tianshou 2.0.1 with the paper's settings. Every key and its default is a field of
# sim2real.agents.dqn_params.DQNParams (docs/guide/dqn.md); override any as algo.<key>=<value>.
defaults:
  - /schema/algo/dqn@_here_
  - _self_

name: dqn
