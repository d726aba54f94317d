# submitit's local executor (what CI exercises; the same code path as Slurm).
defaults:
  - submitit_local
timeout_min: 30
cpus_per_task: 1
gpus_per_node: 0
tasks_per_node: 1
nodes: 1
