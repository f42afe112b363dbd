# sim2real-train --help
app_name: sim2real-train
header: |
  sim2real-train: train one algorithm on one case and backend (or a Gymnasium task), then test its greedy policy.
  Writes episodes.csv, steps.csv, checkpoint.pt and .hydra/ into the run dir (outputs/runs/... or outputs/multirun/...).
footer: |
  Examples:
    sim2real-train algo=pilco case=1v2
    sim2real-train algo=dqn case=1v1 backend=twin seed=3 train.episodes=100
    sim2real-train task=cartpole algo=dqn            # any Gymnasium env (conf/task/)
    sim2real-train -m algo=dqn algo.lr=0.001,0.01,0.1 'seed=range(7)'
    sim2real-train -m hydra/launcher=joblib algo=dqn 'seed=range(8)'
    sim2real-train resume=outputs/runs/<date>/<time>_dqn_1v2_sim_s0
    sim2real-train backend=twin gap=strong backend.gap.seed=3         # a twin with a reality gap (conf/gap/)
    sim2real-train algo=dqn backend=twin gap=mild transfer.mode=finetune transfer.source=<sim run dir>
    sim2real-train arena=rosmap arena.map_yaml=<map_server yaml>          # the field from a ROS map
  Zero-shot tests of a trained run on another backend: sim2real-eval run=<run dir> backend=twin gap=mild
  --cfg job prints the composed config; --info defaults shows where each part comes from.
  Hydra's own options: sim2real-train --hydra-help
template: |
  ${hydra.help.header}
  == Config groups (group=option; *_schema groups hold the validation schemas) ==
  $APP_CONFIG_GROUPS
  == Config (override any key: key=value) ==
  $CONFIG
  ${hydra.help.footer}
