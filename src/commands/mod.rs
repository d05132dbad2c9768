//! The commands of the CLI: what `main.rs` dispatches to (`render`, `import` and
//! `simulate` call the library directly).
//!
//! - [`scenario`]: `cruiser scenario FILE` (a scene end to end)
//! - [`summarize`]: `cruiser summarize DIR` (summaries and plots of an output)
//! - [`forces`]: `cruiser forces STATE` (the force terms of a state)
//! - [`bench`]: `cruiser bench` (throughput of every backend and LAMMPS)
//! - [`stress`]: `cruiser stress INPUT` (stress maps and tables around the cruiser)
//! - [`validation`]: `cruiser validate` (the validation report)
//! - [`movie`]: `cruiser movie RUN_DIR|TRAJECTORY OUT.gif` (one ejection as a movie)
//! - [`report`]: `cruiser report DIR` (one HTML page of a campaign)

pub mod bench;
pub mod forces;
pub mod movie;
pub mod report;
pub mod scenario;
pub mod stress;
pub mod summarize;
pub mod validation;
