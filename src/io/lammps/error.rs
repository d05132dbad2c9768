//! What can go wrong exporting, running or reading LAMMPS.

use std::path::PathBuf;

use crate::engine::simulation::BlowUp;

/// Environment variable that overrides the `lmp` executable.
pub const LMP_ENV: &str = "CRUISER_LMP";

/// What can go wrong exporting, running or reading LAMMPS.
#[derive(Debug, thiserror::Error)]
pub enum LammpsError {
    /// No LAMMPS executable was found.
    #[error("LammpsMissing: no LAMMPS executable found ({searched}). Install the Debian package `lammps` (apt-get install -y lammps), which provides `lmp`, or set {LMP_ENV} to the binary")]
    LammpsMissing {
        /// What was looked for.
        searched: String,
    },
    /// File or process I/O.
    #[error("LAMMPS I/O in {dir}: {source}")]
    Io {
        /// Working directory.
        dir: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// `lmp` exited with an error.
    #[error("LAMMPS failed ({status}) in {dir} (kept for inspection); last output:\n{tail}")]
    Failed {
        /// Exit status.
        status: String,
        /// Working directory, left in place.
        dir: PathBuf,
        /// Last lines of its output.
        tail: String,
    },
    /// The dump could not be read.
    #[error("bad LAMMPS dump: {0}")]
    Parse(String),
    /// A state LAMMPS cannot represent, or a state that changed under us.
    #[error("cannot export to LAMMPS: {0}")]
    Unsupported(String),
    /// Our own run stopped.
    #[error("our simulation stopped: {0}")]
    Ours(#[from] BlowUp),
}
