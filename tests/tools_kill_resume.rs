//! Robustness of the campaign runner, through the built binary:
//! - a run killed with SIGKILL at random moments (seeded delays, at least 20
//!   kills) and rerun to completion gives results byte-identical to an
//!   uninterrupted run, and no output file is ever truncated or corrupt;
//! - an output location that cannot be written is refused with a clear error
//!   before any work is done; a run directory that cannot be created fails
//!   naming it, with the prepared packing already saved for the rerun.

mod common_tools;

use common_tools::{files_under, kill_after, name, scenario_cmd, tiny_scene, with_bytes};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The tiny scene with trajectories on (every 2000 steps, with forces), so the
/// streamed `.dump` files are under test too.
fn scene_file() -> &'static Path {
    static P: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    tiny_scene(&P, "tools_tiny_traj.toml", |text| {
        text + "\n[output]\ntrajectory_stride = 2000\ntrajectory_forces = true\n"
    })
}

fn cmd(out: &Path) -> Command {
    scenario_cmd(scene_file(), out, "1")
}

/// Every visible CSV parses as CSV with one record length; state files load;
/// ejection files hold one summary row; every trajectory parses as a LAMMPS dump.
fn assert_no_corrupt_file(root: &Path) {
    for p in files_under(root) {
        let name = name(&p);
        if name.starts_with('.') || !(name.ends_with(".csv") || name.ends_with(".dump")) {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.ends_with('\n'),
            "{}: no final newline (truncated?)",
            p.display()
        );
        if name.ends_with(".dump") {
            let frames = cruiser::io::dump::read_frames(&text, &p.display().to_string())
                .unwrap_or_else(|e| panic!("{e}"));
            assert!(!frames.is_empty(), "{}", p.display());
            continue;
        }
        let mut rdr = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let n = rdr
            .headers()
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .len();
        for r in rdr.records() {
            let r = r.unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert_eq!(r.len(), n, "{}", p.display());
        }
        if name.starts_with("state_") || name.starts_with("config_") && !name.contains("report") {
            cruiser::io::state_file::read(&p).unwrap_or_else(|e| panic!("{e}"));
        }
        if name.starts_with("ejection_") {
            let row = text.lines().nth(1).unwrap();
            assert!(
                cruiser::analysis::ensemble::EjectionSummary::parse(row).is_some(),
                "{}: bad row {row}",
                p.display()
            );
        }
    }
}

/// The result files to compare: summary.csv, ensemble.csv, every ejection_*.csv,
/// series_*.csv and trajectory_*.dump.
fn results(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let compared = files_under(root).into_iter().filter(|p| {
        let n = name(p);
        n == "summary.csv"
            || n == "ensemble.csv"
            || (!n.starts_with('.')
                && (((n.starts_with("ejection_") || n.starts_with("series_"))
                    && n.ends_with(".csv"))
                    || n.ends_with(".dump")))
    });
    with_bytes(root, compared)
}

/// Run until it finishes or `delay` has passed, then SIGKILL it. Returns whether
/// it was killed and how long it ran.
fn run_for(out: &Path, delay: Duration) -> (bool, Duration) {
    kill_after(cmd(out).stderr(Stdio::null()), delay)
}

fn run_to_completion(out: &Path) {
    let o = cmd(out).output().unwrap();
    assert!(
        o.status.success(),
        "run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn sigkill_at_random_moments_resumes_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("ref");
    let t = Instant::now();
    run_to_completion(&reference);
    let full = t.elapsed();
    let want = results(&reference);
    assert!(want.contains_key("summary.csv"));
    assert_eq!(
        want.keys().filter(|k| k.contains("ejection_")).count(),
        4,
        "{:?}",
        want.keys()
    );
    eprintln!("uninterrupted run: {:.2} s", full.as_secs_f64());

    let mut t_est = full;
    let mut rng = ChaCha8Rng::seed_from_u64(20240611);
    let (mut kills, mut chains) = (0, 0);
    let budget = Instant::now();
    while kills < 20 {
        assert!(
            budget.elapsed() < Duration::from_secs(240),
            "kill loop too slow: {kills} kills in {:?}",
            budget.elapsed()
        );
        chains += 1;
        let out = tmp.path().join(format!("chain{chains}"));
        // Up to four kills in a row on the same directory (resume of a resume);
        // the chain ends early when an attempt finishes before its kill. Delays
        // are seeded fractions of the current estimate of a full run's duration,
        // which follows the machine's load (a fresh attempt that finishes is one).
        for attempt in 0..4 {
            let delay = t_est.mul_f64(rng.random_range(0.02..0.95));
            let (killed, took) = run_for(&out, delay);
            assert_no_corrupt_file(&out);
            if !killed {
                if attempt == 0 {
                    t_est = took;
                }
                break;
            }
            kills += 1;
        }
        run_to_completion(&out);
        assert_no_corrupt_file(&out);
        let got = results(&out);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>(),
            "chain {chains}: different set of result files"
        );
        for (k, v) in &want {
            assert!(
                got[k] == *v,
                "chain {chains}: {k} differs from the uninterrupted run"
            );
        }
    }
    eprintln!(
        "{kills} kills in {chains} chains, {:.1} s",
        budget.elapsed().as_secs_f64()
    );
}

#[test]
fn output_under_a_regular_file_is_refused_before_work() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("not_a_dir");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("out");
    let t = Instant::now();
    let o = cmd(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("not writable") && err.contains(&out.display().to_string()),
        "{err}"
    );
    // Refused up front: no packing was prepared (that takes far longer).
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn blocked_run_directory_fails_naming_it_and_keeps_the_packing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // `runs` is a regular file: the run directory cannot be created.
    std::fs::write(out.join("runs"), "blocker").unwrap();
    let o = cmd(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("runs"), "{err}");
    // The prepared packing is saved, so removing the blocker and rerunning resumes.
    let prepared = out.join("prepared").join("config_000.csv");
    assert!(prepared.exists(), "{err}");
    let before = std::fs::read(&prepared).unwrap();
    std::fs::remove_file(out.join("runs")).unwrap();
    run_to_completion(&out);
    assert_eq!(std::fs::read(&prepared).unwrap(), before);
    assert!(out.join("summary.csv").exists());
    assert!(out.join("runs/c000_d2/before.svg").exists());
    assert!(out.join("runs/c000_d2/after.svg").exists());
}
