#!/bin/bash
# A cruiser campaign through GNU parallel, on a workstation or over ssh:
#   contrib/parallel/campaign.sh SCENE OUT SHARDS [cruiser scenario flags]
# JOBS (default: the number of cores) shards run at once, one thread each;
# HOSTS=host1,host2 spreads them over ssh hosts (`:` is this machine) that see
# OUT and the binary at the same paths. It is this one-liner, then the summary:
#   parallel cruiser scenario SCENE --output OUT --shard {}/SHARDS --threads 1 --quiet ::: $(seq 0 $((SHARDS-1)))
# Rerunning resumes; runs are claimed with advisory locks, so two invocations
# on one OUT never write over each other.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 SCENE OUT SHARDS [cruiser scenario flags]" >&2
  exit 2
fi
scene=$1
out=$2
shards=$3
shift 3
cruiser=${CRUISER:-cruiser}
hosts=()
if [ -n "${HOSTS:-}" ]; then
  hosts=(-S "$HOSTS" --workdir "$PWD")
fi
# Shards that fail by physics exit non-zero; the summary still comes, and lists them.
status=0
parallel "${hosts[@]}" -j "${JOBS:-100%}" --line-buffer --tag \
  "$cruiser" scenario "$scene" --output "$out" --shard {}/"$shards" --threads 1 --quiet "$@" \
  ::: $(seq 0 $((shards - 1))) || status=$?
"$cruiser" summarize "$out"
exit $status
