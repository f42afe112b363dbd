# SLURM through hydra-submitit-launcher (pip install 'sim2real[slurm]'): one CPU job per run.
#   sim2real-train -m hydra/launcher=slurm hydra.launcher.partition=<partition> algo.lr=0.001,0.01,0.1 'seed=range(7)'
# The launcher submits a job array from the login node and waits for it; logs go to <sweep dir>/.submitit/.
# Every key of submitit_slurm (hydra_plugins.hydra_submitit_launcher.config.SlurmQueueConf) is overridable.
defaults:
  - submitit_slurm

timeout_min: 240          # wall-clock limit per job, minutes (400 DQL episodes take minutes on the simulator)
cpus_per_task: 1          # the runner uses one torch thread
mem_gb: 4
tasks_per_node: 1
nodes: 1
array_parallelism: 64     # jobs of the array running at once
partition: null           # set on the command line: hydra.launcher.partition=<name>
