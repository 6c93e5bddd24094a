# Slurm resources per job for the CPU miniature.
timeout_min: 30
cpus_per_task: 1
mem_gb: 4
signal_delay_s: 60
