# Uniformly random moves: the floor every learner must beat.
name: random
