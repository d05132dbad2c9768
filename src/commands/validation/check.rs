//! What a validation check is (a measured value, its limit, a verdict), the
//! settings every section runs with, and what a section returns.

use serde::Serialize;
use std::path::{Path, PathBuf};

/// How a check compares its value with its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Cmp {
    /// Passes when `value <= limit`.
    AtMost,
    /// Passes when `value >= limit`.
    AtLeast,
}

/// One check: a measured value against a limit.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// Section number (1-4).
    pub section: u8,
    /// Short machine-readable name, e.g. `lammps.max_dx_2000`.
    pub name: String,
    /// Measured value (NaN if it could not be measured: then it fails).
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// Comparison.
    pub cmp: Cmp,
    /// Verdict (false whenever `value` is not finite).
    pub passed: bool,
    /// One line: what was measured, in what unit, why this limit.
    pub note: String,
}

impl Check {
    /// A check that passes when `value <= limit`.
    pub fn at_most(section: u8, name: &str, value: f64, limit: f64, note: &str) -> Self {
        Self {
            section,
            name: name.into(),
            value,
            limit,
            cmp: Cmp::AtMost,
            passed: value.is_finite() && value <= limit,
            note: note.into(),
        }
    }
    /// A check that passes when `value >= limit`.
    pub fn at_least(section: u8, name: &str, value: f64, limit: f64, note: &str) -> Self {
        Self {
            section,
            name: name.into(),
            value,
            limit,
            cmp: Cmp::AtLeast,
            passed: value.is_finite() && value >= limit,
            note: note.into(),
        }
    }
    /// A check that could not be run: fails, with the reason.
    pub fn failed(section: u8, name: &str, reason: &str) -> Self {
        Self {
            section,
            name: name.into(),
            value: f64::NAN,
            limit: f64::NAN,
            cmp: Cmp::AtMost,
            passed: false,
            note: format!("NOT RUN: {reason}"),
        }
    }
    /// A yes/no check (value 1 = yes, limit 1).
    pub fn holds(section: u8, name: &str, ok: bool, note: &str) -> Self {
        Self::at_least(section, name, if ok { 1.0 } else { 0.0 }, 1.0, note)
    }
    /// `{"check": NAME, "value": X, "limit": Y, "passed": BOOL}` (NaN as null).
    pub fn json(&self) -> String {
        serde_json::json!({
            "check": self.name,
            "value": self.value,
            "limit": self.limit,
            "passed": self.passed,
        })
        .to_string()
    }
}

/// What a validation run is allowed to cost.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Quick variants (CI): small cases only.
    pub quick: bool,
    /// Where REPORT.md, SVG and CSV files go.
    pub out_dir: PathBuf,
    /// Scratch directory (prepared states shared across variants).
    pub work_dir: PathBuf,
    /// Print progress to stderr.
    pub verbose: bool,
}

impl Settings {
    /// Quick settings writing into `dir` (used by the CI test).
    pub fn quick_in(dir: &Path) -> Self {
        Self {
            quick: true,
            out_dir: dir.to_path_buf(),
            work_dir: dir.join("work"),
            verbose: false,
        }
    }
    pub(crate) fn log(&self, msg: &str) {
        if self.verbose {
            eprintln!("[validate] {msg}");
        }
    }
}

/// The result of one section: checks plus a Markdown chapter for the report.
#[derive(Debug, Clone, Default)]
pub struct SectionResult {
    /// The checks.
    pub checks: Vec<Check>,
    /// Markdown body of the section (tables, figures, discussion).
    pub markdown: String,
    /// Wall time of the section (s).
    pub wall: f64,
}

/// Compact number formatting for tables.
pub fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{x:.3e}")
    } else if a >= 100.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.4}")
    }
}
