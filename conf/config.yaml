# sim2real-train: the primary config. Every key is overridable on the command line (key=value).
# The schema is sim2real.experiment.config.schema.TrainConfig; each group is validated against its dataclass.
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

seed: 0
train:
  episodes: ${algo.train_episodes}  # training episodes (default: the algorithm's own, DQL 400, Deep PILCO 30)
eval:
  episodes: 10           # one-episode tests of the final greedy policy after training (0: none)
resume: null             # sim2real-train resume=<run dir> continues a stopped run
transfer:
  mode: none             # none | finetune (continue transfer.source's final agent) | zero_shot (only test it)
  source: null           # the trained run's dir, or a folder of runs (the one with this algo, case and seed)
output:
  progress: true         # tqdm bar on a terminal; plain lines (every log_every episodes) otherwise
  log_every: 10
torch_threads: 1
torch_flush_denormal: true  # flush denormal floats to zero (x86): trained networks produce them, 2-3x slower fits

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
