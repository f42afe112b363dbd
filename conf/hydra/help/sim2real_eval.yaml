# sim2real-eval --help
app_name: sim2real-eval
header: |
  sim2real-eval: zero-shot transfer. Test the final greedy policy of a trained run on another backend (e.g. the
  real-robot twin with a reality gap) without learning anything. Takes the run's algo, arena, case and detection;
  writes a run dir like sim2real-train's (episodes.csv and steps.csv with test rows only, checkpoint.pt, .hydra/)
  under outputs/eval/... (outputs/eval_multirun/... with -m).
footer: |
  Examples:
    sim2real-eval run=outputs/runs/<date>/<time>_pilco_1v2_sim_s0 backend=twin eval.episodes=10
    sim2real-eval run=<run dir> backend=twin gap=strong backend.gap.seed=3
    sim2real-eval -m run=<run dir> gap=none,mild,strong
  The same from sim2real-train: transfer.mode=zero_shot transfer.source=<run dir> (with the run's algo and case).
  A stopped evaluation continues with sim2real-train resume=<eval run dir>.
template: |
  ${hydra.help.header}
  == Config groups (group=option; *_schema groups hold the validation schemas) ==
  $APP_CONFIG_GROUPS
  == Config (override any key: key=value) ==
  $CONFIG
  ${hydra.help.footer}
