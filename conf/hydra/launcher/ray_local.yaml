# A Ray instance on this machine only, bound to 127.0.0.1, without the dashboard (pip install 'sim2real[ray]'
# in its own venv: hydra-ray-launcher pins cloudpickle<3). One CPU per run; num_cpus: null uses every core.
#   RAY_USAGE_STATS_ENABLED=0 sim2real-train -m hydra/launcher=ray_local algo=dqn 'seed=range(8)'
# make scale-ray builds that venv and runs a small sweep through it.
defaults:
  - ray

ray:
  init:
    address: null
    num_cpus: null
    include_dashboard: false
    _node_ip_address: 127.0.0.1
  remote:
    num_cpus: 1
