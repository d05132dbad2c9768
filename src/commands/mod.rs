//! Commands beyond running a scenario: what `main.rs` dispatches to.
//!
//! - [`bench`]: `cruiser bench` (throughput of every backend and LAMMPS)
//! - [`validation`]: `cruiser validate` (the validation report)

pub mod bench;
pub mod validation;
