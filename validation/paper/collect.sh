#!/bin/bash
# Copy the non-bulky outputs of the paper campaign (<root>/<scene>, root
# output/paper unless given as the argument) into validation/paper/full/<scene>:
# summaries, ensemble statistics, plots, the preparation reports and every
# recorded failure. No time series, no states. A scene missing under <root> is
# left as it is.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=${1:-output/paper}
for s in horizontal upward downward; do
  src=$root/$s
  [ -f "$src/summary.csv" ] || { echo "$s: no summary.csv yet, skipped"; continue; }
  bash validation/paper/collect_dir.sh "$src" validation/paper/full/$s
done
