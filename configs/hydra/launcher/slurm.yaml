# A SLURM cluster through submitit. Install the extra, then sweep:
#   pip install "torchgf[slurm]"
#   torchgf -m hydra/launcher=slurm hydra.launcher.partition=<yours> experiment=exp1_body_schema seed=0,1,2,3
# Every job runs one composed config; results land in multirun/<date>/<time>/<job>/ as on a laptop.
defaults:
  - submitit_slurm

timeout_min: 120
cpus_per_task: 2
mem_gb: 16
nodes: 1
tasks_per_node: 1
array_parallelism: 64
