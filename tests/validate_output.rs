//! `cruiser validate --quick` (or `--only`) never writes over the committed full
//! report: by default it writes to `output/validation-quick`, and pointed at a
//! full report it is refused before any work.

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cruiser");

/// A working directory holding a copy of the committed full report.
fn workdir() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(tmp.path().join("validation")).unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/REPORT.md"),
        tmp.path().join("validation/REPORT.md"),
    )
    .unwrap();
    tmp
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_quick_run_writes_elsewhere_by_default() {
    let tmp = workdir();
    let before = std::fs::read(tmp.path().join("validation/REPORT.md")).unwrap();
    let o = Command::new(BIN)
        .args(["validate", "--quick", "--only", "stability"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let quick = tmp.path().join("output/validation-quick/REPORT.md");
    let text = std::fs::read_to_string(&quick).unwrap();
    assert!(
        text.contains("validate --quick --only 3`"),
        "{}",
        &text[..300]
    );
    assert!(err.contains("output/validation-quick/REPORT.md"), "{err}");
    // The full report and its folder are untouched.
    assert_eq!(
        std::fs::read(tmp.path().join("validation/REPORT.md")).unwrap(),
        before
    );
    assert_eq!(listing(&tmp.path().join("validation")), vec!["REPORT.md"]);
}

#[test]
fn a_quick_run_pointed_at_the_full_report_is_refused_before_work() {
    let tmp = workdir();
    let before = std::fs::read(tmp.path().join("validation/REPORT.md")).unwrap();
    let t = std::time::Instant::now();
    for flags in [&["--quick"][..], &["--only", "4"][..]] {
        let o = Command::new(BIN)
            .arg("validate")
            .args(flags)
            .args(["--output", "validation"])
            .current_dir(tmp.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(
            err.contains("validation/REPORT.md is a full validation report")
                && err.contains("--output"),
            "{err}"
        );
    }
    assert!(
        t.elapsed().as_secs() < 5,
        "refused only after work: {:?}",
        t.elapsed()
    );
    assert_eq!(
        std::fs::read(tmp.path().join("validation/REPORT.md")).unwrap(),
        before
    );
    assert_eq!(listing(&tmp.path().join("validation")), vec!["REPORT.md"]);
}
