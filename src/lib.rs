//! # cruiser: a self-propelled intruder in 2D granular media under gravity
//!
//! Reference implementation of G.-J. J. Gao's cruiser model (see `MODEL.md` in
//! the shared folder and `ARCHITECTURE.md`). Reduced units throughout:
//! [`model::units`].
//!
//! The crate is layered; a layer uses only the layers above it in this list
//! (`tests/layers.rs` checks it, and that no two files import each other in a
//! cycle):
//! 1. [`model`]: what is simulated: units, parameters, particles, the cruiser and
//!    its notch, the box walls, the contact laws, the friction law and its history.
//! 2. [`engine`]: how it moves: contact detection (native, rapier, brute force),
//!    force evaluation, the friction pass, the velocity-Verlet step.
//! 3. [`analysis`]: what is measured from states and time series: the phases of an
//!    ejection, ensemble statistics.
//! 4. [`io`]: files: scenario files, state files, LAMMPS export, import and
//!    cross-check, trajectory dumps, pictures and plots, atomic output.
//! 5. [`protocol`]: the paper's procedure: preparation, ejection, relaxation, one
//!    run, the campaign.
//! 6. [`commands`]: what the CLI runs beyond a scenario: `bench`, `validate`, ...

pub mod model;

pub mod engine;

pub mod analysis;

pub mod io;

pub mod protocol;

pub mod commands;
