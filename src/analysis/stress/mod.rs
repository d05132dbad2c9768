//! Stress: per particle, on the cruiser's surface, and as a coarse-grained
//! continuum field, in the lab frame and in the cruiser's (issue 16, part 1).
//!
//! Definitions (also in `validation/stress/README.md`):
//! - **sign**: compressive positive; pressure `p = tr(sigma)/2`, shear the radius
//!   of Mohr's circle ([`tensor`]). Stress in 2D is force per length
//!   (`eps / d_s^2`).
//! - **contacts**: every force the engine's law loop evaluates, recorded with its
//!   contact point and branch vector ([`contacts`]); gravity is a body force and
//!   not a contact; only the contact (collisional) stress is computed, the
//!   streaming part `sum m v v` is left out (its size is reported,
//!   [`snapshot::SnapshotStress::kinetic_ratio`]).
//! - **virial** of a contact `b (x) f` and each particle's share ([`virial`]).
//! - **per-particle stress** = share / the particle's capped radical Voronoi cell
//!   ([`cells`], [`particle`]).
//! - **surface load** of the cruiser per unit length of outline ([`surface_load`]).
//! - **field**: Lucy coarse-graining with cutoff `c` (default 3 d_s, standard
//!   deviation 0.30 c), each contact spread along its branch vector as in
//!   Goldhirsch's method ([`kernel`], [`field`]), in a [`frame`]: the lab or the
//!   cruiser's (heading up); averages over snapshots in [`average`].
//! - the states at the phase boundaries of an ejection are found online by
//!   [`phase_watch`]; [`snapshot`] computes all of the above for one state.

pub mod average;
pub mod cells;
pub mod contacts;
pub mod field;
pub mod frame;
pub mod kernel;
pub mod particle;
pub mod phase_watch;
pub mod snapshot;
pub mod surface_load;
pub mod tensor;
pub mod virial;
