//! Analysis: what is measured from states and time series, no file formats.
//!
//! - [`phases`]: phases I / II / III of one ejection
//! - [`ensemble`]: the per-ejection record and the statistics over configurations

pub mod ensemble;
pub mod phases;
