# Hydra's submitit launcher on a Slurm cluster (`hydra/launcher=slurm`): one array job per
# batch of the sweep, one task per run. Override any of these on the command line, for example
# hydra.launcher.partition=cpu hydra.launcher.timeout_min=300 (or the Makefile's PARTITION,
# TIME_MIN, CPUS and MEM_GB).
defaults:
  - submitit_slurm
  - _self_

partition: null     # sbatch --partition; null: the cluster's default
timeout_min: 720    # sbatch --time in minutes (a Case-1 run of the paper budget is ≈2.2 h)
cpus_per_task: 1    # a run uses one torch thread (torch_threads)
mem_gb: 4           # sbatch --mem in GB; the largest replay buffer (Cases 2, 3) is ≈0.2 GB
# A run that reaches its time limit is requeued and resumes from its last checkpoint (the
# runner checkpoints every iteration), at most this many times.
max_num_timeout: 3
array_parallelism: 256
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
