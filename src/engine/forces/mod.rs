//! Force evaluation: the one loop over contact candidates that applies the laws of
//! [`crate::model::contact_laws`], shared by every backend, and its fast
//! implementation for the time step.
//!
//! A backend ([`crate::engine::detection`]) only fills a
//! [`Candidates`](crate::engine::candidates::Candidates) list, a superset of the
//! touching pairs; here each candidate is evaluated from the current exact
//! geometry, so a candidate that is not touching adds nothing.
//!
//! - [`law_loop`]: the reference loop, generic over a [`ForceSink`]
//! - [`sinks`]: what it feeds (the integrator's sums, the diagnostic breakdown)
//! - [`pair_table`]: per-pair constants and the portable branch-free pair kernel
//! - `avx2`: the same pair kernel on `[x, y, vx, vy]` rows (x86-64 with AVX2)
//! - [`fast_pass`]: the integrator's force pass without energies (gravity, pair
//!   kernel, walls and cruiser), bit-identical to the law loop
//! - [`kick_drift`]: the fused half kick + drift pass of the optimised step

#[cfg(target_arch = "x86_64")]
mod avx2;
pub mod fast_pass;
pub mod kick_drift;
pub mod law_loop;
pub mod pair_table;
pub mod sinks;
#[cfg(test)]
mod tests;

pub(crate) use fast_pass::flush_tally;
pub use fast_pass::forces_only;
pub use law_loop::{accumulate, Energies, ForceSink, LawContext};
pub use pair_table::PairTable;
pub use sinks::{Breakdown, SumSink};
