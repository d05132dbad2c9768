#!/bin/bash
# Aggregate a campaign once its array is over (submit.sh makes this job depend
# on the array with afterany: a task whose runs failed by physics exits non-zero,
# and the summary lists those failures instead of never being written).
#SBATCH --job-name=cruiser-summary
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=cruiser-summary-%j.log
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: sbatch $0 OUT" >&2
  exit 2
fi
exec "${CRUISER:-cruiser}" summarize "$1"
