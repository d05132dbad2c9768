//! The validation report (`cruiser validate`): every numerical check of the model
//! in one place, each with its measured value, its limit and a verdict.
//!
//! Sections (issue 5):
//! 1. [`lammps_check`]: the LAMMPS cross-check ([`crate::io::lammps`]);
//! 2. [`convergence`]: error of one ejection against run time, over `dt`, backend
//!    and detection mode, relaxation tolerance and check interval;
//! 3. [`stability`]: predicted against observed critical time steps per contact
//!    type, extreme cases, the energy jump at the notch-channel edge;
//! 4. [`agreement`]: backend agreement and the analytic tests, recomputed here.
//!
//! Each section has a quick variant (run in CI by `tests/validate_quick.rs`) and a
//! full one (the committed `validation/REPORT.md`). A check that cannot be run
//! (e.g. `lmp` missing) is a failed check, never a silent pass.

pub mod agreement;
pub mod check;
pub mod convergence;
pub mod lammps_check;
pub mod plot;
pub mod stability;

use check::{fmt_num, Check, Cmp, SectionResult, Settings};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The sections, by number and name (`--only` accepts either).
pub const SECTIONS: [(u8, &str, &str); 4] = [
    (1, "lammps", "LAMMPS cross-check"),
    (2, "convergence", "Error against run time"),
    (
        3,
        "stability",
        "Numerical stability on stiff and extreme cases",
    ),
    (4, "agreement", "Backend agreement and analytic tests"),
];

/// Parse `--only` (a number or a name).
pub fn parse_section(s: &str) -> Option<u8> {
    SECTIONS
        .iter()
        .find(|(n, name, _)| s == n.to_string() || s.eq_ignore_ascii_case(name))
        .map(|s| s.0)
}

/// Run one section.
pub fn run_section(n: u8, s: &Settings) -> SectionResult {
    let t = std::time::Instant::now();
    std::fs::create_dir_all(&s.out_dir).ok();
    std::fs::create_dir_all(&s.work_dir).ok();
    let mut r = match n {
        1 => lammps_check::run(s),
        2 => convergence::run(s),
        3 => stability::run(s),
        4 => agreement::run(s),
        _ => SectionResult {
            checks: vec![Check::failed(n, "unknown_section", "no such section")],
            ..Default::default()
        },
    };
    r.wall = t.elapsed().as_secs_f64();
    r
}

/// The summary table as plain text (one row per check).
pub fn table(results: &[(u8, SectionResult)]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<4} {:<44} {:>12} {:>3} {:>12}  result",
        "sec", "check", "value", "", "limit"
    );
    for (_, r) in results {
        for c in &r.checks {
            let op = match c.cmp {
                Cmp::AtMost => "<=",
                Cmp::AtLeast => ">=",
            };
            let _ = writeln!(
                s,
                "{:<4} {:<44} {:>12} {:>3} {:>12}  {}",
                c.section,
                c.name,
                fmt_num(c.value),
                op,
                fmt_num(c.limit),
                if c.passed { "pass" } else { "FAIL" }
            );
        }
    }
    s
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let date = std::process::Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    format!("{cpu}, {cores} cores available (shared with other builds), {date}")
}

/// What the validation does not cover, stated in every report.
pub const SCOPE: &str = "\
- **Section 2 runs on a reduced scene** (`small-horizontal`: 600 discs before insertion, R = 0.22 L), not the paper's \
4096 discs and R = 0.1 L: the full study (25 relaxations, down to dt = 0.00125 and tol = 1e-7, plus rapier every step, \
which costs 30-70x native in our runs) would take hours on the paper scene (~40 s per relaxation on native at dt = 0.01 and a \
5-minute preparation). The scaling argument is in section 2. One prepared configuration and one ejection \
(delta = 0.5) are studied; delta = 2 and 3.5 and later ejections are not. A smaller scale check (dt and the \
noise floor only, no backend/tolerance/interval rows) runs on 1500 discs with the paper's cruiser size R = 7.56.\n\
- **The LAMMPS cross-check drops the notch** (stock LAMMPS has no notch law), so only states where no disc is in the \
notch channel are compared; the notch walls are validated by the analytic notch tests in `tests/notch.rs` and by \
the critical-dt bisection of section 3. The paper-size LAMMPS divergence run (4096 discs, 1e5 steps) is not redone \
here; its figures are in `validation/lammps/README.md`.\n\
- **Wall times** are single-threaded, on a 2-core machine shared with other builds: ratios between variants \
are meaningful, absolute values only roughly.\n\
- **The health checks detect some instabilities late**: a time step above a one-sided contact's limit (e.g. \
dt = 0.1 > 0.0795 for the notch wall) kicks the disc out of contact with a spurious energy gain instead of \
diverging at once, so the `BlowUp` (runaway overlap) fires only after many kicks, or not within a short run \
(section 3b). A hook that refuses or warns about `model.dt` above the notch-wall limit \
`(2/omega_0)(sqrt(1+zeta^2)-zeta)` in `ModelParams::validate` would close this; it is outside the \
files this report owns.";

/// Where the committed full report lives (`cruiser validate` without flags).
pub const FULL_REPORT_DIR: &str = "validation";

/// The report directory of a run: `out` if given, else [`FULL_REPORT_DIR`] for
/// the full run and `output/validation-quick` or `output/validation-partial`
/// for a quick or partial one (`--quick`, `--only`). A quick or partial run is
/// refused where a full report is (so it never replaces the committed one).
pub fn report_dir(out: Option<&Path>, quick: bool, partial: bool) -> Result<PathBuf, String> {
    let dir = match (out, quick, partial) {
        (Some(o), _, _) => o.to_path_buf(),
        (None, false, false) => PathBuf::from(FULL_REPORT_DIR),
        (None, true, _) => PathBuf::from("output/validation-quick"),
        (None, false, true) => PathBuf::from("output/validation-partial"),
    };
    let existing = dir.join("REPORT.md");
    if quick || partial {
        if let Ok(text) = std::fs::read_to_string(&existing) {
            if is_full_report(&text) {
                return Err(format!(
                    "{} is a full validation report; a {} run does not write over it (its figures would be replaced too): choose another --output, or run the full `cruiser validate`",
                    existing.display(),
                    if quick { "--quick" } else { "partial (--only)" }
                ));
            }
        }
    }
    Ok(dir)
}

/// Whether a `REPORT.md` is from a full run (no `--quick`, every section).
pub fn is_full_report(text: &str) -> bool {
    text.contains("Generated by `cargo run --release -- validate` (")
}

/// Write `REPORT.md` from the section results.
pub fn write_report(results: &[(u8, SectionResult)], s: &Settings) -> std::io::Result<PathBuf> {
    let mut md = String::new();
    let total: usize = results.iter().map(|r| r.1.checks.len()).sum();
    let passed: usize = results
        .iter()
        .map(|r| r.1.checks.iter().filter(|c| c.passed).count())
        .sum();
    let _ = writeln!(md, "# Validation report\n");
    let _ = writeln!(
        md,
        "Generated by `cargo run --release -- validate{}{}` (the source is `src/commands/validation/`). \
         Machine and date: {}. Timings are wall-clock on that shared machine: ratios are \
         meaningful to ~20 %, absolute values only roughly.\n",
        if s.quick { " --quick" } else { "" },
        if results.len() < SECTIONS.len() {
            format!(
                " --only {}",
                results
                    .iter()
                    .map(|r| r.0.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            )
        } else {
            String::new()
        },
        machine()
    );
    let _ = writeln!(
        md,
        "**{passed} of {total} checks pass.** Sections run: {}.\n",
        results
            .iter()
            .map(|(n, r)| format!("{n} ({:.0} s)", r.wall))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(md, "| sec | check | value | limit | result | what |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for (_, r) in results {
        for c in &r.checks {
            let op = match c.cmp {
                Cmp::AtMost => "<=",
                Cmp::AtLeast => ">=",
            };
            let _ = writeln!(
                md,
                "| {} | `{}` | {} | {op} {} | {} | {} |",
                c.section,
                c.name,
                fmt_num(c.value),
                fmt_num(c.limit),
                if c.passed { "pass" } else { "**FAIL**" },
                c.note.replace('|', "\\|")
            );
        }
    }
    let _ = writeln!(md, "\n## What is reduced or left out\n\n{}\n", SCOPE);
    for (n, r) in results {
        let title = SECTIONS
            .iter()
            .find(|x| x.0 == *n)
            .map(|x| x.2)
            .unwrap_or("?");
        let _ = writeln!(md, "\n## {n}. {title}\n");
        md.push_str(&r.markdown);
        md.push('\n');
    }
    let path = s.out_dir.join("REPORT.md");
    crate::io::output::atomic_write(&path, md.as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_and_partial_runs_never_land_on_a_full_report() {
        // Defaults.
        assert_eq!(
            report_dir(None, false, false).unwrap(),
            PathBuf::from("validation")
        );
        assert_eq!(
            report_dir(None, true, false).unwrap(),
            PathBuf::from("output/validation-quick")
        );
        assert_eq!(
            report_dir(None, false, true).unwrap(),
            PathBuf::from("output/validation-partial")
        );
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        // An explicit directory without a report, or with a quick one, is fine.
        assert_eq!(report_dir(Some(d), true, false).unwrap(), d);
        std::fs::write(
            d.join("REPORT.md"),
            "Generated by `cargo run --release -- validate --quick` (x",
        )
        .unwrap();
        assert!(report_dir(Some(d), true, true).is_ok());
        // A full report refuses quick and partial runs, not a full one.
        std::fs::write(
            d.join("REPORT.md"),
            "Generated by `cargo run --release -- validate` (the source",
        )
        .unwrap();
        let e = report_dir(Some(d), true, false).unwrap_err();
        assert!(
            e.contains("full validation report") && e.contains("--output"),
            "{e}"
        );
        assert!(report_dir(Some(d), false, true).is_err());
        assert!(report_dir(Some(d), false, false).is_ok());
        // The committed report is a full one (the guard recognises it).
        let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/REPORT.md");
        assert!(is_full_report(&std::fs::read_to_string(committed).unwrap()));
    }
}
