//! The protocol of MODEL.md: preparation (placement, insertion, overlap removal,
//! relaxation under gravity), then ejection cycles, each relaxed to convergence.
//!
//! - [`placement`]: steps 1-2, random placement and cruiser insertion
//! - [`fire`]: step 3, FIRE overlap removal at g = 0 with the cruiser held
//! - [`relax`]: step 4, the `eta` relaxation criterion
//! - [`ejection`]: step 5, pocket detection and the shift
//! - [`run`]: one run (a configuration at one `delta`): ejections with records
//! - [`campaign`]: the ensemble of runs, parallel, resumable, sharded

pub mod campaign;
pub mod ejection;
pub mod fire;
pub mod layout;
pub mod placement;
pub mod relax;
pub mod run;

use crate::engine::simulation::{BlowUp, Simulation};
use crate::engine::step_threads::{JobGuard, JobShare, StepThreads};
use crate::io::scenario::Scenario;
use crate::model::system::System;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;
use std::sync::Arc;

/// A protocol step failed.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    /// The dynamics blew up.
    #[error("{stage}: {cause}")]
    BlowUp {
        /// Which step.
        stage: String,
        /// What happened.
        cause: BlowUp,
    },
    /// A file could not be read or written.
    #[error("{0}")]
    Io(String),
    /// A setting the protocol cannot work with.
    #[error("{0}")]
    Setup(String),
}

/// Build a simulation of `sys` with the scenario's model, backend and checks.
pub fn simulation(sc: &Scenario, sys: System) -> Result<Simulation, ProtocolError> {
    let det = crate::engine::detection::for_spec(sc.backend, &sc.detection, &sys)
        .map_err(ProtocolError::Setup)?;
    let mut model = sc.model.clone();
    model.friction.cruiser_rotates = sc.cruiser.rotates;
    let mut sim = Simulation::new(sys, model, det);
    sim.check_every = sc.run.check_every;
    sim.max_overlap = sc.run.max_overlap;
    if let Some(t) = JOB_THREADS.with(|t| t.borrow().last().cloned()) {
        sim.threads = t;
    }
    Ok(sim)
}

thread_local! {
    /// The step threads of the campaign jobs running on this thread, innermost
    /// last (see [`job`]).
    static JOB_THREADS: RefCell<Vec<StepThreads>> = const { RefCell::new(Vec::new()) };
}

/// Mark the caller a job of `share` (a campaign's preparation or run) until the
/// returned guard is dropped: the simulations [`simulation`] builds meanwhile on
/// this thread take a spare thread of the pool only while no other job waits
/// and fewer run than the pool has threads (a lone preparation, the last run),
/// [`StepThreads::Shared`].
pub fn job(share: &Arc<JobShare>) -> Job {
    JOB_THREADS.with(|t| t.borrow_mut().push(StepThreads::Shared(share.clone())));
    Job(share.start())
}

/// A running job (see [`job`]).
#[derive(Debug)]
pub struct Job(#[allow(dead_code)] JobGuard);

impl Drop for Job {
    fn drop(&mut self) {
        JOB_THREADS.with(|t| {
            t.borrow_mut().pop();
        });
    }
}

/// Settings of the relaxation after an ejection.
pub fn relax_settings(sc: &Scenario) -> relax::RelaxSettings {
    relax::RelaxSettings {
        steps_per_check: sc.steps_per_check(),
        tolerance: sc.protocol.tolerance,
        max_steps: (sc.protocol.max_time / sc.model.dt).round() as u64,
        stride: sc.output.series_stride,
        force_tolerance: sc.protocol.force_balance_tolerance,
    }
}

/// Settings of the settling under gravity (step 4): the relaxation's, with its
/// own time limit.
pub fn settle_settings(sc: &Scenario) -> relax::RelaxSettings {
    relax::RelaxSettings {
        max_steps: (sc.protocol.settle_max_time / sc.model.dt).round() as u64,
        ..relax_settings(sc)
    }
}

/// What preparing one configuration did.
#[derive(Debug, Clone, PartialEq)]
pub struct PrepReport {
    /// Particles removed at cruiser insertion.
    pub removed: usize,
    /// Overlap removal.
    pub fire: fire::FireReport,
    /// Relaxation under gravity.
    pub relax: relax::RelaxReport,
    /// Friction state (spins, tangential histories) of the settled packing, as
    /// text; `None` when frictionless.
    pub friction: Option<String>,
}

/// The seeded random stream of configuration `config`.
pub fn config_rng(seed: u64, config: u32) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(config as u64);
    rng
}

/// Prepare configuration `config`: place, insert, remove overlaps, relax.
pub fn prepare(
    sc: &Scenario,
    config: u32,
    progress: &mut dyn FnMut(&str, u64, u64),
) -> Result<(System, PrepReport), ProtocolError> {
    let mut rng = config_rng(sc.seed, config);
    let mut sys = placement::random_packing(&sc.packing, &mut rng);
    let mut removed = 0;
    if sc.cruiser.enabled {
        let mut c = sc.cruiser.build(sys.sim_box.side);
        c.fixed = true;
        removed = placement::insert_cruiser(&mut sys, c);
    }
    // Step 3 at g = 0, no damping (a pure energy minimisation), cruiser held.
    let mut fire_scene = sc.clone();
    fire_scene.model.gravity = 0.0;
    fire_scene.model.damping = 0.0;
    let mut sim = simulation(&fire_scene, sys)?;
    progress("overlap removal", 0, sc.fire.max_steps);
    let fire = fire::minimise(&mut sim, &sc.fire);
    if !fire.converged && sc.fire.stop_if_unconverged {
        return Err(ProtocolError::Setup(format!(
            "overlap removal did not converge in {} FIRE steps (largest overlap {:.3e} > fire.overlap_tolerance {:.1e}); the packing may be above jamming: lower packing.packing_fraction or raise fire.max_steps",
            fire.steps, fire.max_overlap, sc.fire.overlap_tolerance
        )));
    }
    // Step 4: gravity on, cruiser free (or held, as an option).
    let hold = sc.protocol.hold_cruiser_while_settling;
    let mut sys = sim.sys;
    sys.time = 0.0;
    if let Some(c) = &mut sys.cruiser {
        c.fixed = hold;
    }
    let mut sim = simulation(sc, sys)?;
    let rs = settle_settings(sc);
    let total = rs.max_steps;
    let relax = relax::relax(&mut sim, &rs, &mut |_, k| {
        progress("settling under gravity", k, total)
    })
    .map_err(|cause| ProtocolError::BlowUp {
        stage: format!("configuration {config}: settling under gravity"),
        cause,
    })?;
    let friction = sim.friction_csv();
    let mut sys = sim.sys;
    sys.time = 0.0;
    // A held cruiser is released at rest (its velocity was never integrated).
    if let Some(c) = &mut sys.cruiser {
        c.fixed = false;
    }
    Ok((
        sys,
        PrepReport {
            removed,
            fire,
            relax,
            friction,
        },
    ))
}
