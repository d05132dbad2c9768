#!/bin/bash
# The stress maps of two geometries of the sweep side by side (issue 16, part 3: the
# best and the worst): `cruiser stress` on each geometry's run directory (one
# ejection from every run's latest state at the given delta, the maps at the phase
# boundaries averaged over the runs, in the cruiser's frame), then the force chains
# and the pressure of the two stacked into one picture each.
#
#   bash validation/geometry/stress_pair.sh [--label horizontal-grain] [--delta 0.5] [--from latest|prepared] BEST WORST
#
# Reads output/geometry/<label>/<NAME> (run_sweep.sh's runs; RUNS=dir overrides the
# parent). --from prepared starts the ejection from each configuration's prepared
# packing (ejection 1) instead of each run's latest state: for a geometry whose
# cruiser has travelled to the box wall, where the latest state cannot eject again
# (maps and pictures then go to stress-prepared/; a delta other than 0.5 adds
# -d<delta>, e.g. stress-prepared-d2/). Writes validation/geometry/data/<label>/stress/<NAME>/ (SUMMARY.txt, the
# maps, surface_load) and validation/geometry/data/<label>/stress/{chains,pressure,shear}_BEST_vs_WORST.png
# (BEST on top; also shear). Resumable (the stress command keeps finished
# ejections). The stacking needs python3 with numpy and matplotlib; without them the
# per-geometry maps are kept and the stacked pictures skipped. CRUISER=path
# overrides the binary.
set -euo pipefail
cd "$(dirname "$0")/../.."
label=horizontal-grain
delta=0.5
from=latest
names=()
while [ $# -gt 0 ]; do
  case $1 in
    --label) label=$2; shift 2 ;;
    --delta) delta=$2; shift 2 ;;
    --from) from=$2; shift 2 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) names+=("$1"); shift ;;
  esac
done
[ ${#names[@]} -eq 2 ] || { echo "give two geometries (BEST WORST)"; exit 2; }
bin=${CRUISER:-}
if [ -z "$bin" ]; then cargo build --release -q; bin=./target/release/cruiser; fi
runs=${RUNS:-output/geometry/$label}
dst=validation/geometry/data/$label/stress
suffix=
[ "$from" = prepared ] && { dst=$dst-prepared; suffix=-prepared; }
# Another delta than the default 0.5 gets its own directory, so its maps never
# overwrite delta 0.5's (e.g. stress-prepared-d2/).
[ "$delta" != 0.5 ] && dst=$dst-d$delta
for g in "${names[@]}"; do
  [ -f "$runs/$g/scenario.toml" ] || { echo "no runs of $g in $runs/$g"; exit 2; }
  out=$runs/$g/stress-d$delta$suffix
  "$bin" stress "$runs/$g" --deltas "$delta" --from "$from" --out "$out" --quiet
  mkdir -p "$dst/$g"
  # The one delta's maps (the command names the directory after its delta).
  maps=$(ls -d "$out"/delta_*)
  cp "$out"/SUMMARY.txt "$maps"/*.png "$maps"/surface_load.* "$dst/$g/"
done
# Stack BEST over WORST (matplotlib reads and writes the PNGs; widths padded white).
python3 - "$dst" "${names[0]}" "${names[1]}" <<'PY' || echo "stacking skipped (needs python3 with numpy and matplotlib); the maps of each geometry are in $dst"
import sys, numpy as np, matplotlib.image as im
dst, a, b = sys.argv[1:4]
for m in ("chains", "pressure", "shear"):
    x, y = (im.imread(f"{dst}/{g}/{m}.png") for g in (a, b))
    c = max(x.shape[2], y.shape[2])
    def pad(z):
        if z.shape[2] < c:
            z = np.concatenate([z, np.ones(z.shape[:2] + (c - z.shape[2],), z.dtype)], axis=2)
        w = max(x.shape[1], y.shape[1])
        return np.concatenate([z, np.ones((z.shape[0], w - z.shape[1], c), z.dtype)], axis=1)
    out = f"{dst}/{m}_{a}_vs_{b}.png"
    im.imsave(out, np.concatenate([pad(x), pad(y)], axis=0))
    print("wrote", out)
PY
