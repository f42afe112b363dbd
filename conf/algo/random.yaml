# Uniformly random moves: the floor every learner must beat.
name: random
train_episodes: 400           # the default of train.episodes for this algorithm
