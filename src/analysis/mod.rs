//! Analysis: what is measured from states and time series, no file formats.
//!
//! - [`phases`]: phases I / II / III of one ejection
//! - [`ensemble`]: the per-ejection record and the statistics over configurations
//! - [`budget`]: the energy budget of an ejection (where the shift energy goes)
//! - [`stress`]: per-particle stress, the cruiser's surface load, coarse-grained
//!   stress fields in the lab and cruiser frames, their averages

pub mod budget;
pub mod ensemble;
pub mod phases;
pub mod stress;
