# Snakemake workflow profile for a SLURM cluster:  snakemake --workflow-profile profiles/slurm
# Needs the SLURM executor plugin: pip install -e ".[slurm]".  Per-rule runtime (min), mem_mb and threads
# (-> cpus-per-task) come from the Snakefile's resources (the chunk jobs' memory from pipeline/perf/cost.py).
executor: slurm
jobs: 100                       # jobs in the queue at a time
cores: 2                        # CPUs of one node: a grouped job runs at most this many chunks at once
latency-wait: 60                # shared file systems show finished files late
# Job status by squeue, so that clusters without accounting (no slurmdbd) work; squeue only sees a finished
# job for MinJobAge seconds, which must be >= 3 x the initial delay below (.ci/slurm-up.sh sets 300 s).
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 5
default-resources:
  runtime: 10
  mem_mb: 1000
# Short chunk jobs are grouped: one SLURM job runs 4 chunks one after another (group-components).
groups:
  chunk: chunks
  mlmc_level: chunks
group-components:
  chunks: 4
# slurm_account / slurm_partition: set them here (default-resources) if your cluster requires them.
