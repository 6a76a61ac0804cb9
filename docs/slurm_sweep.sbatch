#!/bin/bash
# An evsim sweep across the nodes of a Slurm cluster: a job array of 8 tasks, each running a
# deterministic eighth of the sweep's runs (run i goes to task i mod 8) on every core Slurm
# gives it, all into one shared output folder. No server is needed: each task writes its own
# runs/<id>/ folders and its own table (sweep.shard-K-of-8.csv and .parquet).
#
#   sbatch docs/slurm_sweep.sbatch
#   # when every task has finished:
#   evsim sweep merge results/friction/sweep.csv results/friction
#
# A task that fails or is cut off by its time limit can be submitted again (for example
# `sbatch --array=3 docs/slurm_sweep.sbatch`): it skips the runs it already completed. PBS
# (PBS_ARRAY_INDEX) and HTCondor ($(Process)) arrays work the same with `--shard K/N`.
#SBATCH --job-name=evsim-sweep
#SBATCH --array=0-7
#SBATCH --cpus-per-task=8
#SBATCH --mem-per-cpu=200M
#SBATCH --time=01:00:00
#SBATCH --output=evsim-sweep-%A_%a.log

set -euo pipefail

# `cargo install --path .` once on a login node puts evsim on the PATH of the compute nodes
# (if the home directory is shared); otherwise point EVSIM at the binary.
EVSIM=${EVSIM:-evsim}
SPEC=${SPEC:-scenarios/sweeps/friction.toml}
OUT=${OUT:-results/friction}

# --shard slurm reads SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (less
# SLURM_ARRAY_TASK_MIN, so --array=1-8 works too); --quiet: no progress bar in the log.
# Exit status 3: the task's table is written, but some of its runs failed or diverged (the log's
# `error:` line names them, the table's `status` column says which), and Slurm marks the task
# FAILED. For a study in which a diverged run is a result, end the line with `|| [ $? -eq 3 ]`.
"$EVSIM" sweep "$SPEC" --out "$OUT" --shard slurm --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
