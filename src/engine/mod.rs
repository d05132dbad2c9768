//! The engine: contact detection, force evaluation and the time step.
//!
//! - [`candidates`]: the contact candidates a detector hands to the force loop
//! - [`detection`]: the backends (native cell + Verlet list, rapier, brute force)
//! - [`forces`]: the law loop and its fast path (pair table, kernels, fused drift)
//! - [`friction`]: the tangential pass and particle rotation (frictional scenes)
//! - [`simulation`]: the velocity-Verlet step as the algorithm reads, and health
//!   checks; [`fused_step`]: its optimised implementation, bit-identical
//! - [`step_threads`]: how many threads one system's step may use; [`team`]:
//!   the two threads of a step's forks; [`split_order`]: the storage order of a
//!   two-thread segment

pub mod candidates;
pub mod detection;
pub mod forces;
pub mod friction;
pub mod fused_step;
pub mod simulation;
pub mod split_order;
pub mod step_threads;
pub mod team;
