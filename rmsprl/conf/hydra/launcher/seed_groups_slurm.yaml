# Each seed group of a multirun as one Slurm job (`hydra/launcher=seed_groups_slurm`, with
# learner=batched_sac): the seeds of a setting trained in lockstep in one job, as
# hydra/launcher=seed_groups does on this machine. Override any of these on the command line,
# for example hydra.launcher.partition=cpu hydra.launcher.timeout_min=600 (or the Makefile's
# PARTITION, TIME_MIN, CPUS and MEM_GB with LAUNCHER=seed_groups_slurm).
_target_: hydra_plugins.rmsprl_seed_groups.seed_groups_slurm_launcher.SeedGroupsSlurmLauncher
max_seeds: 10       # seeds per group (per job) at most
name: ${hydra.job.name}  # sbatch --job-name
partition: null     # sbatch --partition; null: the cluster's default
timeout_min: 720    # sbatch --time in minutes
cpus_per_task: 1    # a group trains on one core
mem_gb: 8           # sbatch --mem in GB: ten seeds' replay buffers and the JAX runtime
# A group that reaches its time limit is requeued (submitit's signal, signal_delay_s before the
# limit) and its seeds resume from their last checkpoints, at most this many times.
max_num_timeout: 3
signal_delay_s: 120
array_parallelism: 256
additional_parameters: {}  # any other sbatch option, e.g. {qos: low, account: myproject}
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
