# sim2real-eval: the primary config. Zero-shot transfer: test a trained run's final greedy policy on a backend.
# Schema (each key's default and meaning): sim2real.experiment.config.schema.EvalAppConfig; the run's own algo,
# arena, case and detection are used.
defaults:
  - eval_schema
  - backend: twin
  - gap: null            # gap=none|mild|strong: the reality gap of a simulated backend (backend.gap.*)
  - override hydra/help: sim2real_eval
  - _self_

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}_${sim2real_run_label:${run}}_on_${backend.name}_gap-${backend.gap.name}
  sweep:
    dir: outputs/eval_multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${sim2real_run_label:${run}}_on_${backend.name}_gap-${backend.gap.name}
  job:
    chdir: false
  callbacks:
    run_dir_guard:  # refuses a run dir that cannot be claimed before Hydra writes into it; reports skipped jobs
      _target_: sim2real.apps.guard.RunDirGuard
      program: sim2real-eval
  job_logging:
    handlers:
      file:  # a failed write (a full disk) is reported once, the console keeps every line
        class: sim2real.apps.logfile.RunLogHandler
