# Slurm resources per job for the paper budget (1M env steps at the paper's DMC size): one GPU.
timeout_min: 2880
cpus_per_task: 8
mem_gb: 48
gpus_per_node: 1
signal_delay_s: 300
