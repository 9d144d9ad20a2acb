# A Ray cluster (or a local Ray instance). The Ray launcher cannot share an environment with
# the default joblib launcher (it pins cloudpickle<3, joblib>=1.3 needs >=3): use its own venv.
#   pip install "torchgf[ray]"
#   torchgf -m hydra/launcher=ray experiment=exp1_body_schema seed=0,1,2,3
# To join an existing cluster: hydra.launcher.ray.init.address=auto
defaults:
  - ray

ray:
  init:
    address: null
  remote:
    num_cpus: 2
