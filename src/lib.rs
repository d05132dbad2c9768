//! # cruiser: a self-propelled intruder in 2D granular media under gravity
//!
//! Reference implementation of G.-J. J. Gao's cruiser model (see `MODEL.md` in
//! the shared folder and `ARCHITECTURE.md`). Reduced units throughout: [`units`].
//!
//! Physics modules, one concept each:
//! - [`units`], [`params`]: unit system and the validated model parameters
//! - [`particles`], [`cruiser`], [`walls`], [`system`]: the objects and the state
//! - [`contact_laws`]: the force laws as pure functions
//! - [`forces`]: the one loop applying the laws to contact candidates
//! - [`detection`]: contact-detection backends (native, brute force, rapier)
//! - [`simulation`]: the velocity-Verlet time step and health checks
//! - [`state_io`]: state files (CSV)
//! - [`scenario`]: scenario files (TOML) into validated parameters
//! - [`protocol`]: preparation, ejections, relaxation, the ensemble runner
//! - [`lammps`]: export to LAMMPS and the independent cross-check
//! - [`phases`]: phase I/II/III detection of one ejection
//! - [`output`], [`plots`]: atomic file output and SVG figures
//! - [`dump`], [`render`], [`import`]: LAMMPS-dump trajectories, pictures of a
//!   configuration (SVG/PNG), import of LAMMPS data files and dumps
//! - [`bench`]: the `bench` command (throughput, LAMMPS reference, scaling)

pub mod bench;
pub mod contact_history;
pub mod contact_laws;
pub mod cruiser;
pub mod detection;
pub mod dump;
pub mod forces;
pub mod friction;
pub mod import;
pub mod lammps;
pub mod output;
pub mod params;
pub mod particles;
pub mod phases;
pub mod plots;
pub mod protocol;
pub mod render;
pub mod scenario;
pub mod simulation;
pub mod state_io;
pub mod system;
pub mod units;
pub mod validation;
pub mod walls;
