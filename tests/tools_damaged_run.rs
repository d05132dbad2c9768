//! A truncated or hand-edited run directory, through the built binary: a run
//! done to 2 of 4 ejections is damaged, and the rerun to 4 ejections
//! - warns about a missing series file and goes on;
//! - refuses a summary row cut in half, a state file from another scenario and
//!   a prepared packing from another scenario, naming the file, what is wrong and
//!   what to delete, and changes no file;
//! - once the files it names are deleted, ends byte-identical to a run that was
//!   never damaged.

mod common_tools;

use common_tools::{files_under, with_bytes, BIN, TINY};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(out: &Path, ejections: u32) -> Output {
    Command::new(BIN)
        .args(["scenario", TINY, "--output"])
        .arg(out)
        .args(["--quiet", "--threads", "1", "--ejections"])
        .arg(ejections.to_string())
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file under `root` (but hidden ones: the locks) and its bytes.
fn snapshot(root: &Path) -> BTreeMap<String, Vec<u8>> {
    // `.locks/`, temporary files
    let hidden = |p: &PathBuf| {
        p.strip_prefix(root)
            .unwrap()
            .components()
            .any(|c| c.as_os_str().to_string_lossy().starts_with('.'))
    };
    with_bytes(root, files_under(root).into_iter().filter(|p| !hidden(p)))
}

/// The result files compared with the undamaged run.
fn results(root: &Path) -> BTreeMap<String, Vec<u8>> {
    snapshot(root)
        .into_iter()
        .filter(|(k, _)| {
            let n = k.rsplit('/').next().unwrap();
            n == "summary.csv"
                || n == "ensemble.csv"
                || n.starts_with("ejection_")
                || n.starts_with("series_")
                || n == "config_000.csv"
        })
        .collect()
}

fn reference() -> &'static BTreeMap<String, Vec<u8>> {
    static R: std::sync::OnceLock<BTreeMap<String, Vec<u8>>> = std::sync::OnceLock::new();
    R.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("damaged_ref");
        let _ = std::fs::remove_dir_all(&out);
        let o = run(&out, 4);
        assert!(o.status.success(), "{}", stderr(&o));
        results(&out)
    })
}

/// A run directory done to 2 of 4 ejections.
fn half_done(tmp: &Path, name: &str) -> (PathBuf, PathBuf) {
    let out = tmp.join(name);
    let o = run(&out, 2);
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = out.join("runs/c000_d2");
    assert!(dir.join("state_002.csv").exists());
    (out, dir)
}

/// The rerun refuses with a message naming `file` and `why`; no file changed.
fn refused(out: &Path, file: &Path, why: &str) -> String {
    let before = snapshot(out);
    let o = run(out, 4);
    let err = stderr(&o);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains(&file.display().to_string()) && err.contains(why) && err.contains("delete"),
        "expected {} / {why}:\n{err}",
        file.display()
    );
    let after = snapshot(out);
    for (k, v) in &before {
        // Only the summaries (from what is on disk) and the effective scenario
        // (now 4 ejections) are rewritten.
        if k != "scenario.toml"
            && !k.ends_with("summary.csv")
            && !k.ends_with("SUMMARY.txt")
            && !k.ends_with("ensemble.csv")
            && !k.starts_with("plots")
        {
            assert!(
                after.get(k) == Some(v),
                "{k} changed although the run was refused"
            );
        }
    }
    err
}

fn completes_identically(out: &Path) {
    let o = run(out, 4);
    assert!(o.status.success(), "{}", stderr(&o));
    let got = results(out);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        reference().keys().collect::<Vec<_>>()
    );
    for (k, v) in reference() {
        assert!(got[k] == *v, "{k} differs from the undamaged run");
    }
}

#[test]
fn a_missing_series_file_is_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, dir) = half_done(tmp.path(), "series");
    let f = dir.join("series_001.csv");
    std::fs::remove_file(&f).unwrap();
    let o = run(&out, 4);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!("warning: {} is missing", f.display()))
            && err.contains("the run goes on"),
        "{err}"
    );
    // The run went on to 4 ejections, the lost series stays lost.
    assert!(dir.join("ejection_004.csv").exists() && !f.exists());
    let got = results(&out);
    for (k, v) in reference() {
        if !k.ends_with("series_001.csv") {
            assert!(got.get(k) == Some(v), "{k} differs");
        }
    }
}

#[test]
fn a_summary_row_cut_in_half_is_refused_then_redone() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, dir) = half_done(tmp.path(), "cut");
    let f = dir.join("ejection_002.csv");
    let text = std::fs::read_to_string(&f).unwrap();
    std::fs::write(&f, &text[..text.len() * 3 / 4]).unwrap();
    refused(&out, &f, "cut");
    // What it says to delete: that row and everything after it.
    for n in ["ejection_002.csv", "series_002.csv", "state_002.csv"] {
        std::fs::remove_file(dir.join(n)).unwrap();
    }
    completes_identically(&out);
}

#[test]
fn a_state_from_another_scenario_is_refused_then_redone() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, dir) = half_done(tmp.path(), "state");
    // The latest state of the same run in another scene (another seed).
    let other_scene = tmp.path().join("other.toml");
    std::fs::write(
        &other_scene,
        std::fs::read_to_string(TINY)
            .unwrap()
            .replace("seed = 7", "seed = 8"),
    )
    .unwrap();
    let other = tmp.path().join("other");
    let o = Command::new(BIN)
        .arg("scenario")
        .arg(&other_scene)
        .arg("--output")
        .arg(&other)
        .args(["--quiet", "--ejections", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let f = dir.join("state_002.csv");
    std::fs::copy(other.join("runs/c000_d2/state_002.csv"), &f).unwrap();
    let err = refused(&out, &f, "another scenario");
    assert!(
        err.contains("not a state of this run's prepared packing"),
        "{err}"
    );
    std::fs::remove_file(dir.join("ejection_002.csv")).unwrap();
    std::fs::remove_file(dir.join("series_002.csv")).unwrap();
    std::fs::remove_file(&f).unwrap();
    completes_identically(&out);
}

#[test]
fn a_prepared_packing_from_another_scenario_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, _) = half_done(tmp.path(), "prepared");
    let f = out.join("prepared/config_000.csv");
    let mut sys = cruiser::io::state_file::read(&f).unwrap();
    sys.sim_box.side *= 1.25;
    cruiser::io::state_file::write(&sys, &f).unwrap();
    refused(&out, &f, "not a packing of this scenario");
}
