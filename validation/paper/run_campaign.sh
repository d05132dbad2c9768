#!/bin/bash
# The paper campaign, scene by scene, native backend, both cores; resumable:
# rerunning continues after the last complete ejection of every run and skips
# recorded failures. Then collect the non-bulky outputs and measure the claims.
cd "$(dirname "$0")/../.."
cargo build --release
mkdir -p output/paper
for s in upward horizontal downward; do
  /usr/bin/time -v ./target/release/cruiser scenario scenarios/$s.toml --paper \
    --backend native --threads 2 --quiet --output output/paper/$s \
    2> output/paper/$s.log || echo "$s: finished with failures or an error (see output/paper/$s.log)"
done
bash validation/paper/collect.sh
python3 validation/paper/analyze.py validation/paper/full/{horizontal,upward,downward}
