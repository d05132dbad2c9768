#!/bin/bash
# The downward run that MODEL.md's channel rule stalls (configuration 2, delta 3.5),
# under the continuous notch rule (issue 15, candidate 3). Resumable; collects the
# outputs into validation/paper/sensitivity/downward_continuous/.
set -euo pipefail
cd "$(dirname "$0")/../../.."
bin=${CRUISER:-}
if [ -z "$bin" ]; then cargo build --release -q; bin=./target/release/cruiser; fi
out=output/sensitivity/downward_continuous
mkdir -p output/sensitivity
status=0
/usr/bin/time -v "$bin" scenario validation/paper/sensitivity/downward_continuous.toml \
  --configurations 3 --deltas 3.5 --ejections 20 --shard 2/3 --backend native \
  --threads 1 --quiet --output "$out" 2> "$out.log" || status=$?
"$bin" summarize "$out" >> "$out.log" 2>&1 || true
bash validation/paper/collect_dir.sh "$out" validation/paper/sensitivity/downward_continuous
exit $status
