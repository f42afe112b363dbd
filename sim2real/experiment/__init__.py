"""The experiment layer: config schemas, the runner, the run format and the factory."""
