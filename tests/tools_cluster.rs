//! The cluster paths of `contrib/` on a small campaign (two configurations x two
//! deltas x two ejections), each checked against the unsharded run:
//! - `contrib/parallel/campaign.sh` (GNU parallel, 3 shards, 2 at a time): the
//!   summary is byte-identical (needs `parallel`; skipped without it outside CI);
//! - `contrib/slurm/submit.sh` with stand-ins for `sbatch` that run the array
//!   tasks (environment as Slurm sets it, array numbered from 1 to check the
//!   index arithmetic) and then the dependent summary job.

mod common_skip;
mod common_tools;

use common_tools::{scenario_cmd, tiny_scene, two_by_two, BIN};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scene_file() -> &'static Path {
    static P: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    tiny_scene(&P, "tools_cluster.toml", two_by_two)
}

/// The unsharded reference run, once.
fn reference() -> &'static Path {
    static P: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    P.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("tools_cluster_ref");
        let _ = std::fs::remove_dir_all(&out);
        let o = scenario_cmd(scene_file(), &out, "2").output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    })
}

fn assert_same_results(got: &Path) {
    for f in ["summary.csv", "ensemble.csv", "SUMMARY.txt"] {
        let want = std::fs::read(reference().join(f)).unwrap();
        let have = std::fs::read(got.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(want == have, "{f} differs from the unsharded run");
    }
    let rows = std::fs::read_to_string(got.join("summary.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 8, "{rows}");
}

#[test]
fn gnu_parallel_in_three_shards_matches_the_unsharded_run() {
    if !common_skip::parallel_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = Command::new("contrib/parallel/campaign.sh")
        .arg(scene_file())
        .arg(&out)
        .arg("3")
        .env("CRUISER", BIN)
        .env("JOBS", "2")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr).into_owned() + &String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{log}");
    // --tag prefixes each shard's lines with its index: all three ran.
    for i in 0..3 {
        assert!(
            log.lines().any(|l| l.starts_with(&format!("{i}\t"))),
            "{log}"
        );
    }
    assert_same_results(&out);
}

/// A stand-in for `sbatch`: `--array=A-B` runs the script once per task with
/// Slurm's variables, `--dependency` is honoured by running in order; prints a
/// job id as `--parsable` does.
const FAKE_SBATCH: &str = r#"#!/bin/bash
set -euo pipefail
array=""
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --parsable) ;;
    --array=*) array=${1#--array=} ;;
    --dependency=*) echo "$1" >> "$FAKE_SLURM_LOG" ;;
    --*) ;;
    *) args+=("$1") ;;
  esac
  shift
done
id=$(( $(wc -l < "$FAKE_SLURM_LOG") + 100 ))
echo "job $id ${args[0]##*/} array=$array" >> "$FAKE_SLURM_LOG"
if [ -n "$array" ]; then
  # Our test array is numbered from FAKE_ARRAY_BASE, as `--array=1-3` would be.
  lo=$(( ${array%-*} + FAKE_ARRAY_BASE )); hi=$(( ${array#*-} + FAKE_ARRAY_BASE ))
  for t in $(seq "$lo" "$hi"); do
    SLURM_ARRAY_JOB_ID=$id SLURM_ARRAY_TASK_ID=$t SLURM_ARRAY_TASK_MIN=$lo \
      SLURM_ARRAY_TASK_MAX=$hi SLURM_ARRAY_TASK_COUNT=$((hi - lo + 1)) SLURM_CPUS_PER_TASK=1 \
      bash "${args[@]}" >> "$FAKE_SLURM_LOG" 2>&1 || echo "task $t exit $?" >> "$FAKE_SLURM_LOG"
  done
else
  bash "${args[@]}" >> "$FAKE_SLURM_LOG" 2>&1
fi
echo "$id"
"#;

#[test]
fn slurm_array_and_dependent_summary_match_the_unsharded_run() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = tmp.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, FAKE_SBATCH).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&sbatch, std::fs::Permissions::from_mode(0o755)).unwrap();
    let log = tmp.path().join("slurm.log");
    std::fs::write(&log, "").unwrap();
    let out = tmp.path().join("out");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new("contrib/slurm/submit.sh")
        .arg(scene_file())
        .arg(&out)
        .arg("3")
        .env("PATH", path)
        .env("CRUISER", BIN)
        .env("FAKE_SLURM_LOG", &log)
        .env("FAKE_ARRAY_BASE", "1")
        .output()
        .unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        o.status.success(),
        "{}\n{text}",
        String::from_utf8_lossy(&o.stderr)
    );
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("array job 100 (3 shards), summary job "),
        "{said}"
    );
    assert!(text.contains("--dependency=afterany:100"), "{text}");
    assert!(!text.contains("exit"), "a task failed:\n{text}");
    // Three tasks, one shard each: 0/3, 1/3, 2/3 (runs 0 and 3, 1, 2).
    assert_eq!(text.matches(" ejections (2 new)").count(), 4, "{text}");
    assert_same_results(&out);
}
