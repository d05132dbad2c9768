//! Where a campaign keeps its files: the output directory's layout, one function
//! per path, so every writer and reader agrees.

use std::path::{Path, PathBuf};

/// Directory name of a run.
pub fn run_dir(out: &Path, configuration: u32, delta: f64) -> PathBuf {
    out.join("runs")
        .join(format!("c{configuration:03}_d{delta}"))
}

/// Path of a prepared configuration.
pub fn prepared_path(out: &Path, configuration: u32) -> PathBuf {
    out.join("prepared")
        .join(format!("config_{configuration:03}.csv"))
}

/// Path of a prepared configuration's friction state (frictional scenes only).
pub fn prepared_friction_path(out: &Path, configuration: u32) -> PathBuf {
    out.join("prepared")
        .join(format!("config_{configuration:03}.friction.csv"))
}

/// Where a configuration's preparation failure is recorded.
pub fn prepared_failure_path(out: &Path, configuration: u32) -> PathBuf {
    out.join("prepared")
        .join(format!("config_{configuration:03}.failed.txt"))
}

/// Where a run's failure is recorded.
pub fn run_failure_path(out: &Path, configuration: u32, delta: f64) -> PathBuf {
    run_dir(out, configuration, delta).join("failed.txt")
}

/// Path of a configuration's settling checkpoint (while it is being prepared).
pub fn prepared_checkpoint_path(out: &Path, configuration: u32) -> PathBuf {
    out.join("prepared")
        .join(format!("config_{configuration:03}.checkpoint"))
}

/// Lock files live apart from the results (`.locks/`), so that result trees
/// compare equal whoever held them.
fn lock_dir(out: &Path) -> PathBuf {
    out.join(".locks")
}

/// Lock file of a configuration's preparation (see [`crate::protocol::lock`]).
pub fn prepared_lock_path(out: &Path, configuration: u32) -> PathBuf {
    lock_dir(out).join(format!("config_{configuration:03}.lock"))
}

/// Lock file of a run (see [`crate::protocol::lock`]).
pub fn run_lock_path(out: &Path, configuration: u32, delta: f64) -> PathBuf {
    lock_dir(out).join(format!("run_c{configuration:03}_d{delta}.lock"))
}

/// Lock file of the campaign's summaries (`summary.csv`, `ensemble.csv`, plots).
pub fn summary_lock_path(out: &Path) -> PathBuf {
    lock_dir(out).join("summary.lock")
}
