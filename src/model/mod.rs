//! The model: what is simulated, independent of how it is integrated.
//!
//! - [`units`], [`range`], [`params`]: the unit system, the range checks and the
//!   validated model parameters (every MODEL.md **(choice)** a named field)
//! - [`particles`], [`cruiser`], [`walls`], [`system`]: the objects and the state
//! - [`indentation`]: the cruiser's notch of any shape (a polygon in its frame)
//! - [`contact_laws`]: the normal force laws as pure functions
//! - [`friction`], [`contact_history`]: the tangential (Cundall-Strack) law, its
//!   parameters, and the per-contact history it needs
//! - [`lattice`]: a jittered-lattice packing for benchmarks and engine tests

pub mod contact_history;
pub mod contact_laws;
pub mod cruiser;
pub mod friction;
pub mod indentation;
pub mod lattice;
pub mod params;
pub mod particles;
pub mod range;
pub mod system;
pub mod units;
pub mod walls;
