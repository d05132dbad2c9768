#!/bin/bash
# Every variant of the delta-ordering study, one after the other (each resumable;
# rerun to continue). Default order: MODEL.md with the energy budget first, then the
# candidate readings. Usage: bash run_all.sh [variant ...]
cd "$(dirname "$0")"
variants=${*:-model held continuous first_free dt10 grain}
for v in $variants; do
  echo "== $v $(date -u +%H:%M)"
  bash run_variant.sh "$v" || echo "$v: exit $?"
done
