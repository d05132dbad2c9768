#!/bin/bash
# Copy the non-bulky outputs of one campaign output directory SRC into DST:
# summaries, ensemble statistics, energy budgets, plots, the preparation reports,
# every recorded failure and the settled cruiser positions. No time series, no
# states. Used by collect.sh (the paper campaign) and sensitivity/run_variant.sh.
set -euo pipefail
src=$1
dst=$2
[ -f "$src/summary.csv" ] || { echo "$src: no summary.csv yet, nothing copied"; exit 0; }
rm -rf "$dst"
mkdir -p "$dst/plots" "$dst/prepared"
cp "$src"/{scenario.toml,summary.csv,ensemble.csv,SUMMARY.txt} "$dst/"
cp "$src"/plots/*.svg "$dst/plots/"
[ -f "$src/runs/c000_d0.5/after.svg" ] && cp "$src/runs/c000_d0.5/after.svg" "$dst/plots/after_c000_d0.5.svg"
cp "$src"/prepared/*.report.csv "$dst/prepared/" 2>/dev/null || true
cp "$src"/prepared/*.failed.txt "$dst/prepared/" 2>/dev/null || true
for f in "$src"/runs/*/failed.txt; do
  [ -f "$f" ] || continue
  r=$(basename "$(dirname "$f")")
  cp "$f" "$dst/prepared/run_${r}.failed.txt"
done
# The settled cruiser positions (from the prepared states, which stay out of git;
# a scene rebuilt from its committed summary has only the earlier table).
if ! ls "$src"/prepared/config_*[0-9].csv >/dev/null 2>&1 && [ -f "$src/prepared/cruiser_after_settling.csv" ]; then
  cp "$src/prepared/cruiser_after_settling.csv" "$dst/prepared/"
else
python3 - "$src" "$dst" <<'PY'
import glob, re, sys
src, dst = sys.argv[1:3]
with open(f"{dst}/prepared/cruiser_after_settling.csv", "w") as out:
  out.write("configuration,x,y,box_side\n")
  for p in sorted(glob.glob(f"{src}/prepared/config_*.csv")):
      m = re.search(r"config_(\d+)\.csv$", p)
      if not m:
          continue
      side = ""
      for line in open(p):
          if line.startswith("# box_side"):
              side = line.split("=")[1].strip()
          elif line.startswith("cruiser"):
              c = line.split(",")
              out.write(f"{int(m.group(1))},{c[4]},{c[5]},{side}\n")
              break
PY
fi

for f in energy.csv energy_by_delta.csv; do
  [ -f "$src/$f" ] && cp "$src/$f" "$dst/"
done
echo "$src: copied to $dst ($(du -sh "$dst" | cut -f1))"
