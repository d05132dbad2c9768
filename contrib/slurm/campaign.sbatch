#!/bin/bash
# One shard of a cruiser campaign per Slurm array task; submit with submit.sh,
# or by hand:
#   sbatch --array=0-15 contrib/slurm/campaign.sbatch SCENE OUT [cruiser flags]
# Task i of n runs `--shard i/n` (n = the array's size); the tasks share OUT,
# which must be on a file system all nodes see (with flock support: NFSv4,
# GPFS, Lustre mounted with -o flock). Runs and preparations are claimed with
# advisory locks, so overlapping or repeated tasks never write over each other;
# resubmitting the same array resumes what was interrupted.
#SBATCH --job-name=cruiser
#SBATCH --cpus-per-task=2
#SBATCH --time=24:00:00
#SBATCH --output=cruiser-%A_%a.log
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=0-N $0 SCENE OUT [cruiser scenario flags]" >&2
  exit 2
fi
scene=$1
out=$2
shift 2
shards=${SLURM_ARRAY_TASK_COUNT:?"not a job array: submit with sbatch --array=0-N"}
# The shard index counts from the array's first task, whatever its number.
index=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
exec "${CRUISER:-cruiser}" scenario "$scene" --output "$out" \
  --shard "$index/$shards" --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet "$@"
