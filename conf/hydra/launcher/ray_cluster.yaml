# A Ray cluster through hydra-ray-launcher (pip install 'sim2real[ray]'; it pins cloudpickle<3, so keep it in
# its own venv). One CPU per run.
#   RAY_USAGE_STATS_ENABLED=0 sim2real-train -m hydra/launcher=ray_cluster algo.lr=0.001,0.01,0.1 'seed=range(7)'
# ray.init.address: null starts a local Ray instance; "auto" joins the cluster this node belongs to;
# "ray://<head>:10001" a remote one.
defaults:
  - ray

ray:
  init:
    address: null
  remote:
    num_cpus: 1
