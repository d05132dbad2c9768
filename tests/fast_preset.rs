//! The `--fast` preset (issue 17): a tenth of the check interval for the
//! relaxations after an ejection, MODEL.md's rule for the settling. Through the
//! built binary on the tiny scene: the preset is recorded in the effective
//! scenario, the packings are the default's byte for byte, every relaxation runs a
//! whole number (at least one) of the shorter intervals, the default run keeps
//! MODEL.md's rule, and a --fast run goes to its own output directory.

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cruiser");
const TINY: &str = "tests/tools_data/tiny.toml";

fn run(out: &Path, fast: bool) {
    let mut c = Command::new(BIN);
    c.args([
        "scenario",
        TINY,
        "--quiet",
        "--threads",
        "1",
        "--ejections",
        "2",
    ])
    .arg("--output")
    .arg(out);
    if fast {
        c.arg("--fast");
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn relax_steps(out: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head.iter().position(|h| *h == "relax_steps").unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn fast_changes_the_relaxations_only() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("default"), tmp.path().join("fast"));
    run(&a, false);
    run(&b, true);
    let sa = std::fs::read_to_string(a.join("scenario.toml")).unwrap();
    let sb = std::fs::read_to_string(b.join("scenario.toml")).unwrap();
    assert!(!sa.contains("relax_check_interval"), "{sa}");
    // tiny.toml: check_interval = 20, so the preset checks every 2 time units.
    assert!(sb.contains("relax_check_interval = 2.0"), "{sb}");
    assert_eq!(
        std::fs::read(a.join("prepared/config_000.csv")).unwrap(),
        std::fs::read(b.join("prepared/config_000.csv")).unwrap(),
        "the settling must be the default's"
    );
    // dt = 0.01: 2000 steps per check by default, 200 with --fast.
    let (ra, rb) = (relax_steps(&a), relax_steps(&b));
    assert!(ra.iter().all(|s| s % 2000 == 0 && *s >= 2000), "{ra:?}");
    assert!(rb.iter().all(|s| s % 200 == 0 && *s >= 200), "{rb:?}");
    assert!(
        rb.iter().sum::<u64>() < ra.iter().sum::<u64>(),
        "{ra:?} {rb:?}"
    );
}

#[test]
fn fast_without_output_goes_to_its_own_directory() {
    // The default directory of a --fast run is output/<name>-fast, so it never
    // resumes into the default campaign's results. Checked from the message.
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("s.toml");
    let text = std::fs::read_to_string(TINY).unwrap();
    let dir = tmp.path().join("out").join("tiny");
    std::fs::write(
        &scene,
        format!("{text}\n[output]\ndir = \"{}\"\n", dir.display()),
    )
    .unwrap();
    let o = Command::new(BIN)
        .args([
            "scenario",
            scene.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
        ])
        .args(["--ejections", "1", "--fast"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        tmp.path().join("out/tiny-fast/summary.csv").exists(),
        "{err}"
    );
    assert!(!dir.exists(), "{err}");
}
