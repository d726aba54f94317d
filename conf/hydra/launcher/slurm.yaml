# Slurm through submitit: one job per sweep point. Adjust partition/account to your cluster.
# Each job gets one GPU and runs on it (device=cuda picks the job's visible GPU).
defaults:
  - submitit_slurm
timeout_min: 120
cpus_per_task: 4
gpus_per_node: 1
tasks_per_node: 1
nodes: 1
mem_gb: 16
partition: null
array_parallelism: 64
