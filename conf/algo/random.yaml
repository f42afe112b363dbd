# Uniformly random moves: the floor every learner must beat (sim2real.agents.random_agent.RandomParams).
defaults:
  - /schema/algo/random@_here_
  - _self_

name: random
