//! The `stress` command through the built binary (issue 16): the ejection it
//! re-simulates is the run's own, bit for bit (relaxed state and phase
//! boundaries), it resumes without simulating again, its outputs do not depend
//! on the thread count, and bad input is refused with a clear message.

mod common_tools;

use common_tools::{files_under, with_bytes, BIN, TINY};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("stress-command")
        .join(name);
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    p
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "cruiser {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The tiny scene run for 1 or 2 ejections (one configuration, delta 2), once
/// per test process.
fn campaign(n: u32) -> PathBuf {
    static RUNS: [std::sync::OnceLock<PathBuf>; 2] =
        [std::sync::OnceLock::new(), std::sync::OnceLock::new()];
    RUNS[n as usize - 1]
        .get_or_init(|| make_campaign(n))
        .clone()
}

fn make_campaign(n: u32) -> PathBuf {
    let out = scratch(&format!("campaign{n}"));
    ok(&[
        "scenario",
        TINY,
        "--ejections",
        &n.to_string(),
        "--output",
        out.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
    ]);
    out
}

/// One column of a one-row summary CSV, by name.
fn column(file: &Path, name: &str) -> f64 {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head.iter().position(|h| *h == name).unwrap();
    row[k].parse().unwrap()
}

/// Time since the shift of a boundary in a snapshot index.
fn index_time(dir: &Path, boundary: &str) -> f64 {
    let text = std::fs::read_to_string(dir.join("index.csv")).unwrap();
    let row = text
        .lines()
        .find(|l| l.starts_with(&format!("{boundary},")))
        .unwrap();
    row.split(',').nth(1).unwrap().parse().unwrap()
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// When `p` was last written.
fn modified(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

/// Every file under `dir` with its bytes, `SUMMARY.txt` (timings) left out.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let kept = files_under(dir)
        .into_iter()
        .filter(|p| p.file_name().unwrap() != "SUMMARY.txt");
    with_bytes(dir, kept)
}

/// The `stress` command on the whole output directory `one` (both starting
/// states) into `out` with `threads` threads; its stdout.
fn stress_both(one: &Path, out: &Path, threads: &str) -> String {
    ok(&[
        "stress",
        one.to_str().unwrap(),
        "--from",
        "both",
        "--out",
        out.to_str().unwrap(),
        "--threads",
        threads,
        "--quiet",
    ])
}

/// Every one of `names` is a file under `dir`.
fn assert_files(dir: &Path, names: &[&str]) {
    for f in names {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
}

/// The re-simulated ejection in snapshot directory `e` started from the bytes
/// of `before`, relaxed to the bytes of `relaxed`, and its phase boundaries
/// are the times of the run's ejection row `row`.
fn assert_same_ejection(e: &Path, before: &Path, relaxed: &Path, row: &Path) {
    assert_eq!(bytes(&e.join("before_shift.csv")), bytes(before));
    assert_eq!(bytes(&e.join("relaxed.csv")), bytes(relaxed));
    assert_eq!(index_time(e, "end_phase_i"), column(row, "phase_i_end"));
    assert_eq!(index_time(e, "end_phase_ii"), column(row, "phase_ii_end"));
}

#[test]
fn stress_command_re_simulates_the_runs_own_ejections() {
    let one = campaign(1);
    let two = campaign(2);
    let out = one.join("stress-both");
    let text = stress_both(&one, &out, "2");
    assert!(text.contains("2 ejection(s), 2 re-simulated"), "{text}");
    // Ejection 1 from the prepared state is the run's ejection 1.
    let e1 = out.join("snapshots/c000_d2_e001");
    let row = one.join("runs/c000_d2/ejection_001.csv");
    assert_same_ejection(
        &e1,
        &one.join("prepared/config_000.csv"),
        &one.join("runs/c000_d2/state_001.csv"),
        &row,
    );
    assert_eq!(index_time(&e1, "relaxed"), column(&row, "relax_time"));
    // Ejection 2 from the run's latest state is what the longer run did next.
    assert_same_ejection(
        &out.join("snapshots/c000_d2_e002"),
        &one.join("runs/c000_d2/state_001.csv"),
        &two.join("runs/c000_d2/state_002.csv"),
        &two.join("runs/c000_d2/ejection_002.csv"),
    );

    // The maps and tables of the delta.
    let dd = out.join("delta_2");
    assert_files(
        &dd,
        &[
            "pressure.svg",
            "pressure.png",
            "shear.svg",
            "shear.png",
            "chains.svg",
            "chains.png",
            "surface_load.svg",
            "surface_load.csv",
            "field_relaxed.csv",
            "example/lab_pressure.png",
            "example/particles_end_phase_i.csv",
            "example/contacts_after_shift.csv",
        ],
    );
    assert!(bytes(&dd.join("pressure.png")).starts_with(b"\x89PNG"));
    let field = std::fs::read_to_string(dd.join("field_end_phase_ii.csv")).unwrap();
    // Both ejections counted at the cruiser's centre node.
    let centre = field
        .lines()
        .find(|l| l.starts_with("0,0,"))
        .expect("a node at the cruiser centre");
    assert_eq!(centre.split(',').nth(2), Some("2"));
    let prepared = std::fs::read_to_string(one.join("prepared/config_000.csv")).unwrap();
    let n_particles = prepared
        .lines()
        .filter(|l| l.starts_with("particle,"))
        .count();
    let particles = std::fs::read_to_string(dd.join("example/particles_relaxed.csv")).unwrap();
    assert_eq!(particles.lines().count(), n_particles + 1);

    // A rerun simulates nothing and writes the same files, and one thread
    // gives what two gave.
    let before = modified(&e1.join("relaxed.csv"));
    let first = tree(&out);
    let text = stress_both(&one, &out, "1");
    assert!(
        text.contains("0 re-simulated") && text.contains("2 reused"),
        "{text}"
    );
    assert_eq!(modified(&e1.join("relaxed.csv")), before);
    let again = tree(&out);
    assert_eq!(first.len(), again.len());
    for ((p, a), (q, b)) in first.iter().zip(&again) {
        assert_eq!(p, q);
        assert!(a == b, "{p} differs between the runs");
    }
}

#[test]
fn stress_of_a_state_as_it_is() {
    let one = campaign(1);
    let state = one.join("prepared/config_000.csv");
    let out = one.join("state-stress");
    let text = ok(&[
        "stress",
        state.to_str().unwrap(),
        "--state-only",
        "--out",
        out.to_str().unwrap(),
    ]);
    // The scenario comes from the output directory the state lies in.
    assert!(text.contains("scenario.toml"), "{text}");
    assert_files(
        &out,
        &[
            "particles.csv",
            "contacts.csv",
            "field_lab.csv",
            "field_cruiser.csv",
            "surface_load.csv",
            "surface_load.svg",
            "lab.svg",
            "lab.png",
            "cruiser.svg",
            "cruiser.png",
            "SUMMARY.txt",
        ],
    );
    let contacts = std::fs::read_to_string(out.join("contacts.csv")).unwrap();
    for kind in ["pair,", "wall,", "body,"] {
        assert!(
            contacts.lines().any(|l| l.starts_with(kind)),
            "no {kind} contact"
        );
    }
}

#[test]
fn bad_input_is_refused_with_a_clear_message() {
    let one = campaign(1);
    let state = one.join("prepared/config_000.csv");
    let err = |args: &[&str]| {
        let o = run(args);
        assert!(!o.status.success(), "cruiser {args:?} should fail");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // `stress STATE --state-only` with `extra` arguments.
    let err_state_only = |extra: &[&str]| {
        let mut args = vec!["stress", state.to_str().unwrap(), "--state-only"];
        args.extend_from_slice(extra);
        err(&args)
    };
    let e = err(&["stress", one.join("runs").to_str().unwrap()]);
    assert!(e.contains("not an output directory"), "{e}");
    let e = err_state_only(&["--cutoff", "0"]);
    assert!(e.contains("--cutoff = 0 is out of range"), "{e}");
    let e = err_state_only(&["--spacing", "5"]);
    assert!(e.contains("--spacing = 5 is out of range"), "{e}");
    let e = err(&["stress", one.to_str().unwrap(), "--from", "everything"]);
    assert!(e.contains("expected latest, prepared or both"), "{e}");
    let e = err_state_only(&["--scenario", "frictional-upward.toml"]);
    assert!(e.contains("frictional"), "{e}");
    let e = err(&["stress", state.to_str().unwrap(), "--deltas=-1"]);
    assert!(e.contains("--deltas"), "{e}");
    let e = err(&["stress", "/nonexistent/state.csv", "--state-only"]);
    assert!(e.contains("/nonexistent/state.csv"), "{e}");
}
