#!/bin/bash
# Run one sensitivity variant of the delta-ordering study (issue 15) at paper size
# and collect its non-bulky outputs into validation/paper/sensitivity/<variant>/:
#
#   bash validation/paper/sensitivity/run_variant.sh <variant> [extra cruiser flags]
#
# <variant> is a file <variant>.toml here, or `model` for MODEL.md's own horizontal
# scene (scenarios/horizontal.toml). The campaign is the paper's: 10
# configurations x delta 0.5, 2, 3.5 x N = 1..20 (`--paper`), native backend, both
# cores. Resumable: rerun the same command to continue after the last complete
# ejection of every run. CRUISER=path overrides the binary (default: built here).
set -euo pipefail
cd "$(dirname "$0")/../../.."
v=$1; shift
if [ "$v" = model ]; then toml=scenarios/horizontal.toml; else toml=validation/paper/sensitivity/$v.toml; fi
[ -f "$toml" ] || { echo "no variant $v ($toml)"; exit 2; }
bin=${CRUISER:-}
if [ -z "$bin" ]; then cargo build --release -q; bin=./target/release/cruiser; fi
out=output/sensitivity/$v
mkdir -p output/sensitivity
# Variants whose option acts after the preparation (the shift's landing, the
# relaxations' stopping rule) start from the model variant's prepared packings:
# the preparation reads none of their keys, so it would compute the same states.
case $v in
  first_free|arc|stop_dt*)
    src=output/sensitivity/model/prepared
    if [ ! -d "$out/prepared" ] && [ -f "$src/config_009.csv" ]; then
      mkdir -p "$out"; cp -r "$src" "$out/prepared"
      echo "$v: prepared packings copied from $src"
    fi ;;
esac
status=0
/usr/bin/time -v "$bin" scenario "$toml" --paper --backend native --threads 2 --quiet --output "$out" "$@" \
  2> "$out.log" || status=$?
[ $status -eq 0 ] || echo "$v: finished with failures or an error (see $out.log)"
bash validation/paper/collect_dir.sh "$out" validation/paper/sensitivity/$v
exit $status
