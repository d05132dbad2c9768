//! The quick variants of `cruiser validate` (issue 5), run in CI: every section's
//! checks must pass. The full study is `cargo run --release -- validate`, whose
//! output is committed as `validation/REPORT.md`.

mod common_skip;

use cruiser::commands::validation::{self, check::Settings};

fn run(section: u8) {
    let dir = tempfile::tempdir().expect("temp dir");
    let s = Settings::quick_in(dir.path());
    let r = validation::run_section(section, &s);
    let table = validation::table(&[(section, r.clone())]);
    println!("{table}");
    assert!(!r.checks.is_empty(), "section {section} produced no checks");
    let failed: Vec<String> = r
        .checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| format!("{} = {} (limit {}): {}", c.name, c.value, c.limit, c.note))
        .collect();
    assert!(failed.is_empty(), "failed checks:\n{}", failed.join("\n"));
    // The JSON form is one object per check.
    for c in &r.checks {
        let v: serde_json::Value = serde_json::from_str(&c.json()).expect("json");
        assert_eq!(v["check"], c.name.as_str());
        assert_eq!(v["passed"], c.passed);
    }
}

/// Section 1: LAMMPS (fails loudly, as a failed check, if `lmp` is missing in
/// CI; skipped outside CI, see `tests/common_skip`).
#[test]
fn quick_lammps_crosscheck() {
    if !common_skip::lammps_available() {
        return;
    }
    run(1);
}

/// Section 2: error against run time on a 300-disc scene.
#[test]
fn quick_error_against_run_time() {
    run(2);
}

/// Section 3: critical time steps, extreme cases, channel-edge energy jump.
#[test]
fn quick_stability() {
    run(3);
}

/// Section 4: backend agreement and analytic checks.
#[test]
fn quick_agreement_and_analytic() {
    run(4);
}

/// A missing section is a failed check, not a silent pass.
#[test]
fn unknown_section_fails() {
    let dir = tempfile::tempdir().expect("temp dir");
    let r = validation::run_section(9, &Settings::quick_in(dir.path()));
    assert!(r.checks.iter().all(|c| !c.passed));
    assert_eq!(validation::parse_section("stability"), Some(3));
    assert_eq!(validation::parse_section("2"), Some(2));
}
