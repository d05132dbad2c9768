//! The committed report scripts compute the numbers the reports quote
//! (SENSITIVITY.md's table, its landing-rule checks and sunk-in grains, the
//! stopping-rule study of PERFORMANCE.md, the indentation sweep's ranking): each has a
//! self-test on a synthetic data set whose every figure is known by hand, run
//! here so a broken script fails the suite, not a reader.

mod common_skip;

use std::process::Command;

/// Run `script --self-test` and check it passed all its checks.
fn self_test(script: &str) {
    if !common_skip::python_available() {
        return;
    }
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new("python3")
        .arg(format!("{root}/{script}"))
        .arg("--self-test")
        .output()
        .expect("run python3");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("checks pass"),
        "{script} --self-test failed: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn sensitivity_analysis_self_test() {
    self_test("validation/paper/sensitivity/analyze.py");
}

#[test]
fn geometry_analysis_self_test() {
    self_test("validation/geometry/analyze.py");
}

#[test]
fn stopping_study_self_test() {
    self_test("validation/paper/sensitivity/stopping.py");
}

#[test]
fn landing_check_self_test() {
    self_test("validation/paper/sensitivity/landing.py");
}

#[test]
fn sunk_grains_self_test() {
    self_test("validation/paper/sensitivity/sunk.py");
}
