//! Tests that need an external program (`lmp` from the Debian package
//! `lammps`, GNU `parallel`): on a machine without it they are skipped, and the
//! first test of a `cargo test` run that skips says so in one line, with how to
//! enable them; in CI (`CI` set to anything but `false` or `0`, as `.ci/run`
//! does) a missing program is a failure, so a missing reference never looks
//! like a pass there.
#![allow(dead_code)]

use std::io::Write;

/// Whether this run is CI (`CI` set, not `false`, `0` or empty).
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !matches!(v.trim(), "" | "0" | "false" | "FALSE" | "False"))
}

/// Say `line` once per `cargo test` run (all test binaries are children of one
/// cargo process) on the terminal: test output capture does not apply to a
/// direct write to stderr.
fn say_once(key: &str, line: &str) {
    let marker = std::env::temp_dir().join(format!(
        "cruiser-test-skip-{key}-{}",
        std::os::unix::process::parent_id()
    ));
    static SAID: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let mut said = SAID.lock().unwrap();
    if said.iter().any(|k| k == key) {
        return;
    }
    said.push(key.to_string());
    let first = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&marker)
        .is_ok();
    if first || std::env::var_os("CRUISER_SKIP_SAY_ALWAYS").is_some() {
        let _ = std::io::stderr().write_all(format!("\n{line}\n").as_bytes());
    }
}

/// Whether `lmp` is there. Missing: a failure (the `LammpsMissing` error) in CI
/// or when `CRUISER_LMP` names a binary; otherwise the test should return early.
pub fn lammps_available() -> bool {
    match cruiser::io::lammps::find_lmp() {
        Ok(_) => true,
        Err(e) => {
            if in_ci() || std::env::var_os(cruiser::io::lammps::LMP_ENV).is_some() {
                panic!("{e}");
            }
            say_once(
                "lammps",
                "SKIPPED: the LAMMPS cross-check tests (lammps_crosscheck, lammps_friction, validate_quick::quick_lammps_crosscheck) need `lmp`, not found on PATH. Install the Debian package `lammps` (or set CRUISER_LMP=/path/to/lmp) to run them; with CI=true a missing `lmp` fails them.",
            );
            false
        }
    }
}

/// Whether GNU `parallel` is on PATH (same rules as [`lammps_available`]).
pub fn parallel_available() -> bool {
    on_path_or_skip(
        "parallel",
        "GNU parallel is missing: install the Debian package `parallel` (.ci/run does)",
        "SKIPPED: the GNU parallel campaign test (tools_cluster) needs `parallel`, not found on PATH. Install the Debian package `parallel` to run it; with CI=true a missing `parallel` fails it.",
    )
}

/// Whether `python3` is on PATH (same rules as [`lammps_available`]): the report
/// scripts' self-tests need it.
pub fn python_available() -> bool {
    on_path_or_skip(
        "python3",
        "python3 is missing: install the Debian package `python3` (.ci/run does)",
        "SKIPPED: the report scripts' self-tests (report_scripts) need `python3`, not found on PATH. Install it to run them; with CI=true a missing `python3` fails them.",
    )
}

/// Whether `program` is on PATH; if not, a panic with `missing` in CI, else
/// `skip` said once and `false`.
fn on_path_or_skip(program: &str, missing: &str, skip: &str) -> bool {
    let found = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file()));
    if found {
        return true;
    }
    if in_ci() {
        panic!("{missing}");
    }
    say_once(program, skip);
    false
}
