# sim2real-train: the primary config. Every key is overridable on the command line (key=value); each key's
# default and meaning is in its schema, sim2real.experiment.config.schema.TrainConfig (sim2real-train --help,
# docs/guide/configuration.md). Each group is validated against its dataclass.
defaults:
  - train_schema
  - task: arena
  - arena: icra2019
  - case: 1v2
  - backend: sim
  - gap: null            # gap=none|mild|strong: the reality gap of a simulated backend (backend.gap.*)
  - detection: default
  - algo: pilco
  - override hydra/help: sim2real
  - _self_

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${sim2real.run_name:${algo.name},${task.name},${task.env_id},${case.name},${backend.name}}_s${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${sim2real.run_name:${algo.name},${task.name},${task.env_id},${case.name},${backend.name}}_s${seed}
  job:
    chdir: false
  callbacks:
    run_dir_guard:  # refuses a run or sweep dir that cannot be claimed before Hydra writes into it; reports skipped jobs
      _target_: sim2real.apps.guard.RunDirGuard
  job_logging:
    handlers:
      file:  # train.log; a failed write (a full disk) is reported once, the console keeps every line
        class: sim2real.apps.logfile.RunLogHandler
