#!/bin/bash
# Submit a cruiser campaign to Slurm: an array of SHARDS tasks, one shard each,
# then a summary job that runs when the whole array has ended.
#   contrib/slurm/submit.sh SCENE OUT SHARDS [cruiser scenario flags]
#   e.g. CRUISER=$PWD/target/release/cruiser \
#        contrib/slurm/submit.sh scenarios/upward.toml output/upward 30 --paper --backend native
# Extra sbatch options (partition, account, time) go in SBATCH_ARGS.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 SCENE OUT SHARDS [cruiser scenario flags]" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
scene=$1
out=$2
shards=$3
shift 3
# shellcheck disable=SC2086 # SBATCH_ARGS is a list of options
array=$(sbatch --parsable ${SBATCH_ARGS:-} --array=0-$((shards - 1)) \
  "$here/campaign.sbatch" "$scene" "$out" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
summary=$(sbatch --parsable ${SBATCH_ARGS:-} --dependency=afterany:"$array" \
  "$here/summarize.sbatch" "$out")
echo "array job $array ($shards shards), summary job ${summary%%;*}; results in $out"
