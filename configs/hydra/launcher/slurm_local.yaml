# submitit's local executor: the SLURM launcher's code path on this machine, without a cluster
# (useful to check a sweep before submitting it).  pip install "torchgf[slurm]"
defaults:
  - submitit_local

timeout_min: 60
cpus_per_task: 1
nodes: 1
tasks_per_node: 1
