# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm; install it with
# pip install -e ".[slurm]"). Use:
#
#   snakemake --profile profiles/slurm
#
# Every job of the pipeline is one SLURM job: one per cell for the input check and the fit,
# a few for pooling and figures. Adjust the partition (and the account, if your cluster
# needs one: slurm-account, or slurm-no-account: true) to your cluster; resources per rule
# are below, measured on the shipped cohort (benchmarks/, README) with headroom.
executor: slurm
# jobs in the queue at once
jobs: 100
# seconds to wait for an output to appear on a shared file system after a job ended
latency-wait: 60
# resubmit a failed job once (a node lost, a time limit hit); a bad input fails again
retries: 1
# keep going when one cell fails: the other cells' results are kept
keep-going: true
# rerun jobs that a killed run left incomplete
rerun-incomplete: true
# what every job asks for unless its rule says otherwise (runtime in minutes)
default-resources:
  slurm_partition: debug
  mem_mb: 1000
  runtime: 10
  cpus_per_task: 1
# per rule: the fits are the heavy per-cell jobs (tens of seconds and about 200 MB on the
# shipped cohort, see benchmarks/fit/; a cell with many more marked points takes longer;
# every fit ends within config fit.time_budget_s)
set-resources:
  fit:
    mem_mb: 1000
    runtime: 30
  verification:
    mem_mb: 2000
    runtime: 30
  design:
    mem_mb: 1000
    runtime: 30
# how SLURM reports job states: sacct needs the accounting database (slurmdbd); squeue works
# on any cluster while the finished jobs are still known to slurmctld (MinJobAge)
slurm-status-command: squeue
