//! The protocol of MODEL.md: preparation (placement, insertion, overlap removal,
//! relaxation under gravity), then ejection cycles, each relaxed to convergence.
//!
//! - [`placement`]: steps 1-2, random placement and cruiser insertion
//! - [`fire`]: step 3, FIRE overlap removal at g = 0 with the cruiser held
//! - [`relax`]: step 4, the `eta` relaxation criterion
//! - [`ejection`]: step 5, pocket detection and the shift
//! - [`run`]: one run (a configuration at one `delta`): ejections with records
//! - [`campaign`]: the ensemble of runs, parallel, resumable, sharded
//! - [`checkpoint`]: checkpoints of the settling, so a killed preparation resumes
//! - [`lock`]: advisory locks, so two processes never write into one run
//! - [`integrity`]: a damaged or foreign run directory is found before a resume
//! - [`replay`]: the first ejection of a run re-simulated, for a movie

pub mod campaign;
pub mod checkpoint;
pub mod ejection;
pub mod fingerprint;
pub mod fire;
pub mod integrity;
pub mod layout;
pub mod lock;
pub mod placement;
pub mod relax;
pub mod replay;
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
    /// A file a resume would build on is damaged or belongs to another scenario
    /// (see [`integrity`]); never recorded as a failure, since deleting the file
    /// fixes it.
    #[error("{0}")]
    Damaged(String),
}

/// Build a simulation of `sys` with the scenario's model, backend and checks.
pub fn simulation(sc: &Scenario, sys: System) -> Result<Simulation, ProtocolError> {
    // The tangential histories hold three wall slots per grain (engine/friction.rs).
    let fr = &sc.model.friction;
    if let (Some(c), true) = (&sys.cruiser, fr.cruiser.mu > 0.0 || fr.notch.mu > 0.0) {
        if c.wall_count() > 3 || c.smooth_joints() > 0 {
            return Err(ProtocolError::Setup(format!(
                "the cruiser's indentation has {} walls ({} smooth joints); cruiser or notch friction allows at most 3 walls meeting at corners",
                c.wall_count(),
                c.smooth_joints()
            )));
        }
    }
    let det = crate::engine::detection::for_spec(sc.backend, &sc.detection, &sys)
        .map_err(ProtocolError::Setup)?;
    let mut model = sc.model.clone();
    model.friction.cruiser_rotates = sc.cruiser.rotates;
    let mut sim = Simulation::new(sys, model, det);
    sim.check_every = sc.run.check_every;
    sim.max_overlap = sc.run.max_overlap;
    sim.set_pair_skin(sc.detection.pair_skin);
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
        steps_per_check: sc.relax_steps_per_check(),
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
        steps_per_check: sc.steps_per_check(),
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
    /// The settling resumed from a checkpoint: its step and the wall-clock
    /// seconds spent before it.
    pub resumed: Option<(u64, f64)>,
}

/// Checkpoints of a preparation's settling (see [`checkpoint`]).
#[derive(Clone, Copy)]
pub struct PrepCheckpoints<'a> {
    /// The checkpoint file: resumed from if it exists, rewritten every `every` steps.
    pub path: &'a std::path::Path,
    /// Steps between checkpoints (0: none written; an existing one is still used).
    pub every: u64,
    /// Told the checkpoint's step when the settling resumes from it.
    pub on_resume: &'a dyn Fn(u64),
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
    prepare_resumable(sc, config, None, progress)
}

/// [`prepare`], resuming the settling from `checkpoints.path` if that exists and
/// writing checkpoints there (at the start of the settling, then every
/// `checkpoints.every` steps). The result is bit-identical to [`prepare`]'s,
/// resumed or not. The caller removes the checkpoint once the prepared state is
/// saved.
pub fn prepare_resumable(
    sc: &Scenario,
    config: u32,
    checkpoints: Option<PrepCheckpoints>,
    progress: &mut dyn FnMut(&str, u64, u64),
) -> Result<(System, PrepReport), ProtocolError> {
    let started = std::time::Instant::now();
    let rs = settle_settings(sc);
    let stage = || format!("configuration {config}: settling under gravity");
    let resume = match checkpoints {
        Some(c) if c.path.exists() => Some(load_checkpoint(sc, config, c.path)?),
        _ => None,
    };
    let (mut sim, meta, from) = match resume {
        Some(ck) => {
            let mut sim = simulation(&preparation_scene(sc), ck.at_reference())?;
            ck.apply(&mut sim).map_err(|e| {
                ProtocolError::Setup(format!(
                    "{}: {e}; delete it to prepare configuration {config} from the start",
                    checkpoints.map_or_else(String::new, |c| c.path.display().to_string())
                ))
            })?;
            if let Some(c) = checkpoints {
                (c.on_resume)(ck.progress.steps);
            }
            (sim, ck.meta, Some(ck.progress))
        }
        None => {
            let (sim, removed, fire) = place_and_unjam(sc, config, progress)?;
            let meta = checkpoint::PrepMeta {
                configuration: config,
                scenario: fingerprint::fingerprint_hash(sc),
                removed,
                fire,
                elapsed_seconds: 0.0,
            };
            (sim, meta, None)
        }
    };
    let total = rs.max_steps;
    let mut observe = |_: &mut Simulation, k: u64| progress("settling under gravity", k, total);
    let mut save = |s: &Simulation, p: &relax::RelaxProgress| -> Result<(), String> {
        let c = checkpoints.expect("saving only with checkpoints");
        let meta = checkpoint::PrepMeta {
            elapsed_seconds: meta.elapsed_seconds + started.elapsed().as_secs_f64(),
            ..meta
        };
        checkpoint::write(c.path, s, p, &meta).map_err(|e| format!("{}: {e}", c.path.display()))
    };
    let ckpts = checkpoints
        .filter(|c| c.every > 0)
        .map(|c| relax::Checkpoints {
            every: c.every,
            save: &mut save,
        });
    let resumed = from.map(|p| (p.steps, meta.elapsed_seconds));
    let relax =
        relax::relax_resumable(&mut sim, &rs, &mut observe, from, ckpts).map_err(|e| match e {
            relax::RelaxStop::BlowUp(cause) => ProtocolError::BlowUp {
                stage: stage(),
                cause,
            },
            relax::RelaxStop::Checkpoint(m) => ProtocolError::Io(m),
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
            removed: meta.removed,
            fire: meta.fire,
            relax,
            friction,
            resumed,
        },
    ))
}

/// Read a settling checkpoint and check that it belongs to this configuration
/// of this scenario.
fn load_checkpoint(
    sc: &Scenario,
    config: u32,
    path: &std::path::Path,
) -> Result<checkpoint::SettleCheckpoint, ProtocolError> {
    let delete = |what: String| {
        ProtocolError::Setup(format!(
            "{}: {what}; delete it to prepare configuration {config} from the start",
            path.display()
        ))
    };
    let ck = checkpoint::read(path).map_err(|e| delete(e.to_string()))?;
    if ck.meta.configuration != config {
        return Err(delete(format!(
            "a checkpoint of configuration {}, not {config}",
            ck.meta.configuration
        )));
    }
    if ck.meta.scenario != fingerprint::fingerprint_hash(sc) {
        return Err(delete(
            "written for a different scenario (model, packing, cruiser, protocol or backend differ)"
                .into(),
        ));
    }
    Ok(ck)
}

/// Steps 1-3: place the discs, insert the cruiser, remove the overlaps; returns
/// the simulation of the settling (gravity on, the cruiser free or held), the
/// particles removed and the FIRE report.
pub fn place_and_unjam(
    sc: &Scenario,
    config: u32,
    progress: &mut dyn FnMut(&str, u64, u64),
) -> Result<(Simulation, usize, fire::FireReport), ProtocolError> {
    let (mut sim, removed) = fire_simulation(sc, config)?;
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
    Ok((simulation(&preparation_scene(sc), sys)?, removed, fire))
}

/// Steps 1-2 for configuration `config` of `sc` (placement, insertion) and the
/// simulation step 3 minimises: at g = 0, no damping (a pure energy
/// minimisation), the cruiser held. Returns it and the particles the insertion
/// removed.
pub fn fire_simulation(sc: &Scenario, config: u32) -> Result<(Simulation, usize), ProtocolError> {
    let mut rng = config_rng(sc.seed, config);
    let mut sys = placement::random_packing(&sc.packing, &mut rng);
    let mut removed = 0;
    if sc.cruiser.enabled {
        let mut c = sc.cruiser.build(sys.sim_box.side);
        c.fixed = true;
        removed = placement::insert_cruiser(&mut sys, c);
    }
    let mut fire_scene = preparation_scene(sc);
    fire_scene.model.gravity = 0.0;
    fire_scene.model.damping = 0.0;
    Ok((simulation(&fire_scene, sys)?, removed))
}

/// The scene the preparation's simulations run: `sc` with the preparation's
/// detection settings ([`crate::engine::detection::DetectionSpec::for_preparation`]:
/// the same trajectories, a cheaper skin for rapier while the packing falls).
fn preparation_scene(sc: &Scenario) -> Scenario {
    let mut s = sc.clone();
    s.detection = sc.detection.for_preparation(sc.backend);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relax_check_interval_changes_the_relaxations_only() {
        let mut sc = Scenario::default();
        assert_eq!(relax_settings(&sc).steps_per_check, 100_000);
        assert_eq!(settle_settings(&sc).steps_per_check, 100_000);
        sc.protocol.relax_check_interval = Some(250.0);
        sc.validate().unwrap();
        assert_eq!(relax_settings(&sc).steps_per_check, 25_000);
        assert_eq!(settle_settings(&sc).steps_per_check, 100_000);
        // A relaxation must have room for one of its own intervals.
        let mut long = sc.clone();
        long.protocol.relax_check_interval = Some(2.0 * long.protocol.max_time);
        let err = long.validate().unwrap_err().to_string();
        assert!(err.contains("protocol.max_time"), "{err}");
        // Absent, the fingerprint (and so every committed output) is MODEL.md's.
        let mut d = Scenario::default();
        assert_eq!(
            crate::protocol::fingerprint::fingerprint(&d),
            crate::protocol::fingerprint::fingerprint(&Scenario::default())
        );
        d.protocol.relax_check_interval = Some(1000.0);
        assert_ne!(
            crate::protocol::fingerprint::fingerprint(&d),
            crate::protocol::fingerprint::fingerprint(&Scenario::default())
        );
    }
}
