#!/bin/bash
# The optimal-indentation sweep (issue 16, part 3): one paper-size campaign per
# geometry of geometries.csv, collected and analysed.
#
#   bash validation/geometry/run_sweep.sh [--scene horizontal|upward|downward] [--body grain] [--tag TAG] [NAME ...]
#   bash validation/geometry/run_sweep.sh --smoke [NAME ...]
#
# Each geometry NAME (default: all of geometries.csv, in its order, the paper's
# square first) runs the scene's campaign with that indentation: 10
# configurations x delta 0.5, 2 x N = 1..20, the paper's relaxation rule, native
# backend, both cores; its outputs go to output/geometry/<scene>/<NAME> and the
# non-bulky ones (summary, ensemble, energy budgets, preparation reports,
# plots) are collected to validation/geometry/data/<scene>/<NAME>; then
# analyze.py writes the tables and figures to
# validation/geometry/data/analysis-<scene>. The horizontal scenes are the
# committed scenes/*.toml; the vertical ones are written by make_scenes.py into
# output/geometry/scenes-<scene>.
#
# Resumable: rerun the same command; a finished geometry (marker `done` in its
# output, holding the flags it finished under) is skipped when the flags are the
# same (rerun with more ejections in EXTRA and it is extended), an interrupted one resumes after its last complete ejection
# of every run (the campaign's own resume, results bit-identical to an
# uninterrupted run). A geometry that ends with failures is collected anyway and
# the sweep goes on; rerunning retries nothing that was recorded as failed.
#
# --body grain: the sweep with the body spring on the grain's length scale
# (model.body_stiffness = "grain", the reading that reproduces the paper's
# ordering: validation/paper/SENSITIVITY.md, candidate 6); scenes written from
# validation/paper/sensitivity/<scene>_grain.toml (grain.toml for horizontal)
# into output/geometry/scenes-<scene>-grain, runs and data under <scene>-grain.
#
# --tag TAG: runs and data under <scene>[-grain]-TAG instead, so the same
# geometries can run again under another rule beside the sweep (a run directory
# refuses to resume under a different relaxation rule): e.g. the best geometry
# under the paper's rule, `--body grain --tag paper-rule rect_w4_d2` without
# EXTRA=--fast.
#
# --smoke: the whole chain at reduced size on the small scene
# (scenarios/small-horizontal.toml with each geometry, --configurations 2
# --ejections 3), into $OUT (default /tmp/cruiser-geometry-smoke), default
# geometries rect_w2_d2 and round_w3_d2. A few CPU minutes.
#
# CRUISER=path overrides the binary (default: built here); THREADS (default 2);
# EXTRA="flags" adds cruiser flags to every campaign (e.g. a cheaper relaxation
# preset of issue 17, only where its ensemble-level error study keeps the
# sweep's measures within one standard error; REPORT.md says which was used).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=validation/geometry
scene=horizontal
smoke=0
body=pair_mean
tag=
names=()
while [ $# -gt 0 ]; do
  case $1 in
    --scene) scene=$2; shift 2 ;;
    --smoke) smoke=1; shift ;;
    --body) body=$2; shift 2 ;;
    --tag) tag=$2; shift 2 ;;
    -h|--help) sed -n '2,46p' "$0"; exit 0 ;;
    *) names+=("$1"); shift ;;
  esac
done
case $scene in horizontal|upward|downward) ;; *) echo "unknown scene $scene"; exit 2 ;; esac
case $body in pair_mean|grain) ;; *) echo "unknown --body $body (pair_mean or grain)"; exit 2 ;; esac
if [ ${#names[@]} -eq 0 ]; then
  if [ $smoke = 1 ]; then names=(rect_w2_d2 round_w3_d2)
  else mapfile -t names < <(tail -n +2 $here/geometries.csv | cut -d, -f1); fi
fi
bin=${CRUISER:-}
if [ -z "$bin" ]; then cargo build --release -q; bin=./target/release/cruiser; fi
threads=${THREADS:-2}
read -r -a extra <<< "${EXTRA:-}"

if [ $smoke = 1 ]; then
  root=${OUT:-/tmp/cruiser-geometry-smoke}
  scenes=$root/scenes; data=$root/data; runs=$root/runs
  python3 $here/make_scenes.py --base scenarios/small-horizontal.toml --out "$scenes" "${names[@]}"
  size=(--configurations 2 --ejections 3)
else
  label=$scene; [ $body = grain ] && label=$scene-grain
  [ -n "$tag" ] && label=$label-$tag
  root=output/geometry/$label
  runs=$root; data=$here/data/$label
  if [ $scene = horizontal ] && [ $body = pair_mean ]; then scenes=$here/scenes
  else
    base=scenarios/$scene.toml
    if [ $body = grain ]; then
      base=validation/paper/sensitivity/${scene}_grain.toml
      [ $scene = horizontal ] && base=validation/paper/sensitivity/grain.toml
    fi
    scenes=output/geometry/scenes-$label
    python3 $here/make_scenes.py --base "$base" --out "$scenes" "${names[@]}"
  fi
  size=()
fi
mkdir -p "$runs" "$data"
failed=()
for g in "${names[@]}"; do
  toml=$scenes/$g.toml
  [ -f "$toml" ] || { echo "no scene $toml"; exit 2; }
  out=$runs/$g
  # The marker holds the flags the geometry finished under: the same command skips
  # it, other flags (e.g. EXTRA="--fast --ejections 10" then EXTRA=--fast, which
  # extends every run from 10 ejections to 20) resume it.
  flags="${size[*]} ${extra[*]}"
  if [ -f "$out/done" ] && [ "$(cat "$out/done")" = "$flags" ]; then echo "$g: done, skipped"; continue; fi
  mkdir -p "$out"
  echo "$g: running ($(date '+%F %T'))"
  status=0
  /usr/bin/time -v "$bin" scenario "$toml" "${size[@]}" --backend native --threads "$threads" --quiet --output "$out" "${extra[@]}" \
    >> "$out.log" 2>&1 || status=$?
  grep -E "Elapsed|User time|System time" "$out.log" | tail -3 | sed "s/^/$g: /"
  if [ $status -eq 0 ]; then echo "$flags" > "$out/done"; else failed+=("$g"); echo "$g: finished with failures or an error (see $out.log)"; fi
  bash validation/paper/collect_dir.sh "$out" "$data/$g"
done
python3 $here/analyze.py --self-test
python3 $here/analyze.py "$data" --out "$(dirname "$data")/analysis-$(basename "$data")" | tee "$(dirname "$data")/analysis-$(basename "$data").md"
[ ${#failed[@]} -eq 0 ] || { echo "geometries with failures: ${failed[*]}"; exit 1; }
