//! The time step: velocity Verlet (kick-drift-kick) over the shared force loop.
//!
//! One step, top to bottom ([`Simulation::step`], the reference to read first):
//! 1. half kick   `v += F / m * dt/2`   (particles, and the cruiser unless held)
//! 2. drift       `x += v * dt`
//! 3. detect      the backend refreshes the contact candidates if needed
//! 4. forces      `F(x(t+dt), v(t+dt/2))`: damping sees the half-step
//!    velocity, as in LAMMPS
//! 5. half kick   `v += F / m * dt/2`
//!
//! [`Simulation::run`] takes many such steps through the optimised, fused path of
//! [`crate::engine::fused_step`], bit-identical to repeated [`Simulation::step`].
//! Every [`Simulation::check_every`] steps the force pass also sums the energy
//! terms (same arithmetic for the forces, so observing never changes a trajectory)
//! and a health check stops the run on NaN, runaway overlap or a cruiser at a wall.

use crate::engine::candidates::Candidates;
use crate::engine::detection::detector::{Detector, Moved};
use crate::engine::forces::law_loop::{cruiser_energy, cruiser_region};
use crate::engine::forces::{accumulate, Energies, LawContext, PairTable, SumSink};
use crate::engine::friction::FrictionState;
use crate::engine::split_order::SplitOrder;
use crate::engine::step_threads::{Probe, StepThreads};
use crate::engine::team::Team;
use crate::model::params::ModelParams;
use crate::model::system::{cell_order, System};

/// Why a run was stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BlowUp {
    /// A position, velocity or energy became NaN or infinite.
    #[error("non-finite state at t = {time} (step {step}): {what}. The time step is probably above the stability limit (dt = {dt}); lower model.dt")]
    NonFinite {
        /// Simulated time.
        time: f64,
        /// Step count.
        step: u64,
        /// Which quantity.
        what: String,
        /// The time step in use.
        dt: f64,
    },
    /// An overlap grew past the allowed limit.
    #[error("runaway overlap: relative overlap {overlap:.3} (limit {limit}) at t = {time} (step {step}): contacts are too stiff for dt = {dt} or bodies were driven together; lower model.dt or raise run.max_overlap")]
    Overlap {
        /// Simulated time.
        time: f64,
        /// Step count.
        step: u64,
        /// The largest overlap seen.
        overlap: f64,
        /// The configured limit.
        limit: f64,
        /// The time step in use.
        dt: f64,
    },
    /// The cruiser reached a box wall, which the model has no law for.
    #[error("the cruiser touches the box wall at t = {time} (step {step}), centre ({x:.3}, {y:.3}): the model has no cruiser-wall law; start it further from the walls or use a bigger box")]
    CruiserAtWall {
        /// Simulated time.
        time: f64,
        /// Step count.
        step: u64,
        /// Cruiser centre x.
        x: f64,
        /// Cruiser centre y.
        y: f64,
    },
}

/// Health and energy figures from the last checked step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Energy terms (potential from the force pass, kinetic at full step).
    pub energies: Energies,
    /// Largest relative pair or wall overlap.
    pub max_overlap: f64,
    /// Largest particle-cruiser overlap (large on purpose right after an ejection).
    pub max_cruiser_overlap: f64,
    /// Particles touching the cruiser.
    pub cruiser_contacts: usize,
}

/// Running sums of an energy budget, kept while [`Simulation::tally`] is on: each
/// step adds `dt` times the power at its force evaluation (positions at `t + dt`,
/// the half-step velocities the dashpots see), so with the change of kinetic and
/// potential energy they close the budget to the integrator's `O(dt^2)` error.
/// Frictional scenes also dissipate in the tangential contacts, which are not
/// summed here.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tally {
    /// Energy dissipated by the particle-particle dashpots, `sum dt b (v_ij . n)^2`.
    pub pair: f64,
    /// Energy dissipated by the notch-wall dashpots, `sum dt b_C (v_iC . n)^2`.
    pub notch: f64,
    /// Work of the particles' contact forces on the cruiser, `sum dt F_c . v_C`.
    pub cruiser_work: f64,
    /// Its positive part, `sum dt max(F_c . v_C, 0)`: the work of the thrust.
    pub cruiser_work_positive: f64,
    /// Energy the notch rule created where a centre changed region (see
    /// `engine::forces::law_loop::cruiser_region`): at each change, the cruiser's
    /// potential on that particle by the new region's laws minus by the old one's,
    /// at the same position. MODEL.md's channel partition is not conservative: a
    /// grain crossing into the channel beside a wall gains up to 0.5 eps at once.
    pub partition: f64,
}

/// Where the detector built the current candidates
/// ([`Simulation::detection_reference`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionReference<'a> {
    /// Particle x at the build, storage order.
    pub x: &'a [f64],
    /// Particle y at the build.
    pub y: &'a [f64],
    /// Cruiser position at the build.
    pub cruiser: Option<[f64; 2]>,
}

/// A system, its model, a detection backend and the integrator state.
pub struct Simulation {
    /// The state being integrated.
    pub sys: System,
    /// The model parameters (validated).
    pub model: ModelParams,
    pub(super) ctx: LawContext,
    pub(super) detector: Box<dyn Detector>,
    pub(super) cand: Candidates,
    pub(super) table: PairTable,
    pub(super) table_valid: bool,
    /// Steps taken since construction.
    pub steps: u64,
    /// Health-check and energy interval in steps.
    pub check_every: u64,
    /// Relative overlap (`delta / d_ij`, wall `(d_i - 2h)/d_i`) above which the run
    /// is stopped.
    pub max_overlap: f64,
    /// Figures from the last checked step.
    pub stats: StepStats,
    /// Re-sort the particle storage by cell at every contact rebuild (see
    /// [`Simulation::sort_by_cell`]). Off by default: the protocol keeps storage
    /// indices across steps (`protocol::run` records the ejected particles by
    /// index), which a reorder would silently invalidate.
    pub sort_on_rebuild: bool,
    scratch_fx: Vec<f64>,
    scratch_fy: Vec<f64>,
    /// The last force pass left the particle forces in the pair kernel's
    /// accumulators (`p.fx`, `p.fy` stale; only inside [`Simulation::run`]).
    pub(super) forces_in_acc: bool,
    /// Rotation and tangential history; `None` in frictionless scenes.
    pub friction: Option<FrictionState>,
    /// How many threads [`Simulation::run`]'s steps may use (the same bits on
    /// any number).
    pub threads: StepThreads,
    /// The measured choice between one thread and two (see [`Simulation::run`]).
    pub(super) probe: Probe,
    /// The energy budget's running sums; `None` (the default) sums nothing.
    pub tally: Option<Tally>,
    /// Per particle: the notch-rule region at the last step it was a cruiser
    /// candidate, and that step (for [`Tally::partition`]).
    pub(super) tally_region: Vec<(bool, u64)>,
    /// The storage order of the two-thread segments of [`Simulation::run`].
    pub split: SplitOrder,
    /// [`Simulation::run`]'s pair kernel computes only the pairs within this
    /// distance of touching, refiltered when the particles have moved it
    /// (`PairTable::arm_kept`; the same bits at any value). `None`: the whole
    /// candidate list. Default: the detector's ([`Detector::kept_pair_skin`]).
    pub pair_skin: Option<f64>,
    /// The drift pass's displacement summary against the kept pairs' reference,
    /// for the force pass of the same step.
    pub(super) kept_moved: Option<Moved>,
}

impl Simulation {
    /// Default health-check interval.
    pub const DEFAULT_CHECK_EVERY: u64 = 200;
    /// Default runaway-overlap limit: a centre reached its partner's centre or the
    /// wall. Ejections in this soft model legitimately reach ~0.85 (an ejected
    /// particle carries ~0.35 eps into a single collision).
    pub const DEFAULT_MAX_OVERLAP: f64 = 1.0;

    /// Set up and evaluate the initial forces (so the first half kick is right).
    pub fn new(sys: System, model: ModelParams, detector: Box<dyn Detector>) -> Self {
        let mut s = Self {
            ctx: LawContext::new(&model),
            sys,
            model,
            detector,
            cand: Candidates::default(),
            table: PairTable::default(),
            table_valid: false,
            steps: 0,
            check_every: Self::DEFAULT_CHECK_EVERY,
            max_overlap: Self::DEFAULT_MAX_OVERLAP,
            stats: StepStats::default(),
            sort_on_rebuild: false,
            scratch_fx: Vec::new(),
            scratch_fy: Vec::new(),
            forces_in_acc: false,
            friction: None,
            threads: StepThreads::default(),
            probe: Probe::default(),
            tally: None,
            tally_region: Vec::new(),
            split: SplitOrder::default(),
            pair_skin: None,
            kept_moved: None,
        };
        s.pair_skin = s.detector.kept_pair_skin();
        if s.model.friction.is_on() {
            s.friction = Some(FrictionState::new(s.model.friction, &s.sys));
        }
        s.detector.update(&s.sys, &mut s.cand);
        if let Some(f) = &mut s.friction {
            f.remap(&s.sys, &s.cand);
        }
        let _ = s.compute_forces(true);
        s.add_friction(false);
        s
    }

    /// Let the detector refresh the candidates; a rebuild invalidates the pair table.
    #[inline]
    fn detect(&mut self) {
        self.detect_moved(None, None);
    }

    /// [`Simulation::detect`], with the displacement summary of the drift pass if
    /// it made one. Returns whether the storage was reordered.
    /// With a `team`, the detector may use two threads.
    #[inline]
    pub(super) fn detect_moved(&mut self, moved: Option<Moved>, team: Option<&Team>) -> bool {
        let rebuilt = match moved {
            Some(m) => self
                .detector
                .update_moved_on(&self.sys, &mut self.cand, m, team),
            None => self.detector.update(&self.sys, &mut self.cand),
        };
        if rebuilt {
            self.table_valid = false;
            if let Some(f) = &mut self.friction {
                f.remap(&self.sys, &self.cand);
            }
            if self.sort_on_rebuild {
                return self.reorder();
            }
        }
        false
    }

    /// Reorder the particle storage by cell (row-major cells of width
    /// `max d + skin`-ish, ascending old index within a cell) for cache locality,
    /// then re-detect. Ids travel with their particles; every storage index held
    /// outside the simulation is invalid afterwards (map through the returned
    /// order, or use ids). Forces and velocities are permuted, not recomputed, so the
    /// state is exactly the same state; only the order of later force sums changes
    /// (results then agree to rounding, not bit for bit, with an unsorted run).
    /// Returns `order`: new slot `k` holds the particle that was at `order[k]`.
    pub fn sort_by_cell(&mut self) -> Vec<usize> {
        let order = cell_order(&self.sys);
        self.sys.particles.permute(&order);
        if let Some(f) = &mut self.friction {
            f.permute(&order);
        }
        self.detector.invalidate();
        self.table_valid = false;
        if self.detector.update(&self.sys, &mut self.cand) {
            self.table_valid = false;
            if let Some(f) = &mut self.friction {
                f.remap(&self.sys, &self.cand);
            }
        }
        order
    }

    fn reorder(&mut self) -> bool {
        let order = cell_order(&self.sys);
        if order.iter().enumerate().all(|(k, &i)| k == i) {
            return false;
        }
        self.sys.particles.permute(&order);
        self.detector.invalidate();
        self.detector.update(&self.sys, &mut self.cand);
        if let Some(f) = &mut self.friction {
            f.permute(&order);
            f.remap(&self.sys, &self.cand);
        }
        true
    }

    /// The detection backend's name.
    pub fn backend_name(&self) -> String {
        self.detector.name()
    }

    /// Number of full contact detections so far.
    pub fn detections(&self) -> u64 {
        self.detector.detections()
    }

    /// Set [`Simulation::pair_skin`] from a scene's `[detection] pair_skin`:
    /// omitted, the detector's default ([`Detector::kept_pair_skin`]); `0`,
    /// the whole list.
    pub fn set_pair_skin(&mut self, pair_skin: Option<f64>) {
        self.pair_skin = match pair_skin {
            None => self.detector.kept_pair_skin(),
            Some(s) if s > 0.0 => Some(s),
            Some(_) => None,
        };
    }

    /// The pairs the pair kernel computed at its last pass (the kept ones, see
    /// [`Simulation::pair_skin`], or the whole list), and the kept pairs'
    /// filters so far.
    pub fn kept_pairs(&mut self) -> (usize, u64) {
        self.table.kept_stats()
    }

    /// Current contact candidates.
    pub fn candidates(&self) -> &Candidates {
        &self.cand
    }

    /// Where the detector built the current candidates, if it keeps that: the
    /// particles' `(x, y)` and the cruiser's position. A detector built afresh at
    /// these positions lists the same candidates in the same order and rebuilds at
    /// the same later steps, so a checkpoint that stores them resumes bit for bit
    /// (`protocol::checkpoint`).
    pub fn detection_reference(&self) -> Option<DetectionReference<'_>> {
        let (x, y) = self.detector.reference(self.sys.particles.len())?;
        Some(DetectionReference {
            x,
            y,
            cruiser: self.detector.cruiser_reference(),
        })
    }

    /// Positions were changed by hand: re-detect and recompute forces now.
    pub fn positions_changed(&mut self) {
        self.detector.invalidate();
        self.detect();
        let _ = self.compute_forces(true);
        self.add_friction(false);
    }

    /// Bodies were moved by a small step (e.g. a minimiser): let the detector
    /// decide whether to re-detect, then recompute forces.
    pub fn refresh_forces(&mut self) {
        self.detect();
        let _ = self.compute_forces(true);
        self.add_friction(false);
    }

    /// Replace the model (e.g. switch gravity on) and recompute forces.
    pub fn set_model(&mut self, model: ModelParams) {
        self.ctx = LawContext::new(&model);
        self.model = model;
        self.table_valid = false;
        let _ = self.compute_forces(true);
        self.add_friction(false);
    }

    /// One velocity-Verlet step, the reference implementation (see the module doc):
    /// half kick, drift, detect, forces, half kick. [`Simulation::run`] takes the
    /// same steps through the fused path of [`crate::engine::fused_step`], tested
    /// bit-identical to this one.
    pub fn step(&mut self) {
        let dt = self.model.dt;
        self.half_kick(dt);
        self.drift(dt);
        self.detect();
        self.steps += 1;
        let observe = self.steps.is_multiple_of(self.check_every);
        let power = self.compute_forces(observe);
        self.add_friction(true);
        self.tally_step(dt, power);
        self.half_kick(dt);
        self.sys.time += dt;
    }

    /// `v += F / m * dt/2` for the particles, their spins (frictional scenes) and
    /// the cruiser unless it is held.
    fn half_kick(&mut self, dt: f64) {
        let h = 0.5 * dt;
        if let Some(f) = &mut self.friction {
            f.half_kick(dt);
        }
        let p = &mut self.sys.particles;
        for i in 0..p.len() {
            let s = h * p.inv_m[i];
            p.vx[i] += s * p.fx[i];
            p.vy[i] += s * p.fy[i];
        }
        if let Some(c) = &mut self.sys.cruiser {
            if !c.fixed {
                let s = h / c.mass;
                c.vel[0] += s * c.force[0];
                c.vel[1] += s * c.force[1];
            }
        }
    }

    /// `x += v dt` for the particles (and their angles), and the cruiser unless held.
    fn drift(&mut self, dt: f64) {
        if let Some(f) = &mut self.friction {
            f.drift(&mut self.sys, dt);
        }
        let p = &mut self.sys.particles;
        for i in 0..p.len() {
            p.x[i] += dt * p.vx[i];
            p.y[i] += dt * p.vy[i];
        }
        if let Some(c) = &mut self.sys.cruiser {
            if !c.fixed {
                c.pos[0] += dt * c.vel[0];
                c.pos[1] += dt * c.vel[1];
            }
        }
    }

    /// `F(x(t + dt), v(t + dt/2))` by the law loop; with `observe`, also the energy
    /// terms and health figures of [`Simulation::stats`] (the same arithmetic for
    /// the forces, so observing never changes a trajectory). Returns the power
    /// dissipated by the dashpots, `[pair, notch]`.
    pub(super) fn compute_forces(&mut self, observe: bool) -> [f64; 2] {
        if observe {
            self.compute_forces_with::<true>()
        } else {
            self.compute_forces_with::<false>()
        }
    }

    /// Add one step to the energy budget (if it is kept): `dt` times the
    /// dashpots' power and the contact forces' power on the cruiser, all at the
    /// force evaluation just made.
    pub(super) fn tally_step(&mut self, dt: f64, power: [f64; 2]) {
        let Some(t) = &mut self.tally else { return };
        // A two-thread pass's pair power comes one pass late
        // ([`PairTable::late_tally`]): the pass before's now, if it was
        // pending, and this one's with the next (or [`Simulation::settle_tally`]).
        let (late, deferred) = self.table.late_tally();
        if let Some(p) = late {
            t.pair += dt * p;
        }
        if !deferred {
            // A pass that sums its own: first any still pending before it.
            if let Some(p) = crate::engine::forces::flush_tally(&mut self.table) {
                t.pair += dt * p;
            }
            t.pair += dt * power[0];
        }
        t.notch += dt * power[1];
        if let Some(c) = &self.sys.cruiser {
            // Region changes since the previous step: the energy the rule created.
            let p = &self.sys.particles;
            if self.tally_region.len() != p.len() {
                self.tally_region = vec![(false, u64::MAX); p.len()];
            }
            let step = self.steps;
            for &i in &self.cand.cruiser {
                let i = i as usize;
                let pos = [p.x[i], p.y[i]];
                let region = cruiser_region(c, pos, self.ctx.notch_rule);
                let (prev, seen) = self.tally_region[i];
                if seen.wrapping_add(1) == step && prev != region {
                    t.partition += cruiser_energy(c, pos, p.d[i], &self.ctx, region)
                        - cruiser_energy(c, pos, p.d[i], &self.ctx, prev);
                }
                self.tally_region[i] = (region, step);
            }
            // The contact force: the total minus the cruiser's weight.
            let mg = c.mass * self.ctx.g;
            let gravity = match self.ctx.tilt {
                None => [0.0, -mg],
                Some([s, cs]) => [mg * s, -mg * cs],
            };
            let p = (c.force[0] - gravity[0]) * c.vel[0] + (c.force[1] - gravity[1]) * c.vel[1];
            t.cruiser_work += dt * p;
            t.cruiser_work_positive += dt * p.max(0.0);
        }
    }

    /// Add the pair power of the last two-thread pass, still pending
    /// ([`PairTable::late_tally`]), to the energy budget: at the end of every
    /// block of [`Simulation::run`], so that no pass is pending between two calls.
    pub(super) fn settle_tally(&mut self) {
        if let Some(p) = crate::engine::forces::flush_tally(&mut self.table) {
            let t = self
                .tally
                .as_mut()
                .expect("only the tally leaves a pass pending");
            t.pair += self.model.dt * p;
        }
    }

    fn compute_forces_with<const E: bool>(&mut self) -> [f64; 2] {
        let p = &mut self.sys.particles;
        let mut fx = std::mem::take(&mut p.fx);
        let mut fy = std::mem::take(&mut p.fy);
        fx.iter_mut().for_each(|f| *f = 0.0);
        fy.iter_mut().for_each(|f| *f = 0.0);
        let mut sink = SumSink::<E>::new(&mut fx, &mut fy);
        accumulate(&self.sys, &self.cand, &self.ctx, &mut sink);
        let (fc, energies, max_overlap, max_cruiser_overlap, contacts) = (
            sink.fc,
            sink.energies,
            sink.max_overlap,
            sink.max_cruiser_overlap,
            sink.cruiser_contacts,
        );
        let power = [sink.power_pair, sink.power_notch];
        self.sys.particles.fx = fx;
        self.sys.particles.fy = fy;
        if let Some(c) = &mut self.sys.cruiser {
            c.force = fc;
        }
        if E {
            self.stats = StepStats {
                energies,
                max_overlap,
                max_cruiser_overlap,
                cruiser_contacts: contacts,
            };
        }
        power
    }

    /// Add the tangential forces and torques (frictional scenes only). `advance`:
    /// this is the step's force evaluation, so the contact histories move on.
    pub(super) fn add_friction(&mut self, advance: bool) {
        if let Some(f) = &mut self.friction {
            let p = &mut self.sys.particles;
            let mut fx = std::mem::take(&mut p.fx);
            let mut fy = std::mem::take(&mut p.fy);
            let mut fc = self.sys.cruiser.as_ref().map_or([0.0; 2], |c| c.force);
            f.add_tangential(
                &self.sys,
                &self.cand,
                &self.ctx,
                self.model.dt,
                advance,
                &mut fx,
                &mut fy,
                &mut fc,
            );
            self.sys.particles.fx = fx;
            self.sys.particles.fy = fy;
            if let Some(c) = &mut self.sys.cruiser {
                c.force = fc;
            }
            self.stats.energies.tangential = f.spring_energy;
        }
    }

    /// The friction state (spins, tangential histories) as CSV; `None` when
    /// frictionless.
    pub fn friction_csv(&self) -> Option<String> {
        self.friction.as_ref().map(|f| f.to_csv(&self.sys))
    }

    /// Restore a friction state written by [`Simulation::friction_csv`] and
    /// recompute the forces with it. A no-op in a frictionless simulation.
    pub fn restore_friction(&mut self, text: &str) -> Result<(), String> {
        if let Some(f) = &mut self.friction {
            f.load_csv(text, &self.sys, &self.cand)?;
            let _ = self.compute_forces(true);
            self.add_friction(false);
        }
        Ok(())
    }

    /// Energy terms at the current positions (kinetic from the current velocities).
    /// Uses scratch force arrays: observing never changes the trajectory.
    pub fn energies(&mut self) -> Energies {
        self.detect();
        let n = self.sys.particles.len();
        self.scratch_fx.clear();
        self.scratch_fx.resize(n, 0.0);
        self.scratch_fy.clear();
        self.scratch_fy.resize(n, 0.0);
        let mut sink = SumSink::<true>::new(&mut self.scratch_fx, &mut self.scratch_fy);
        accumulate(&self.sys, &self.cand, &self.ctx, &mut sink);
        let mut e = sink.energies;
        e.kinetic = self.sys.kinetic_energy();
        if let Some(f) = &self.friction {
            e.kinetic += f.rotational_energy();
            e.tangential = f.spring_energy;
        }
        e
    }

    /// Net external force on the system over its weight, `|sum F| / W`: the
    /// contact forces cancel pairwise, so `sum F` is the wall forces plus gravity.
    /// A fixed cruiser is not part of the system: its force on the particles then
    /// counts as external, and its weight is not in `W`. NaN without gravity.
    pub fn force_imbalance(&self) -> f64 {
        let p = &self.sys.particles;
        let (mut fx, mut fy) = (0.0, 0.0);
        let mut m: f64 = p.m.iter().sum();
        for i in 0..p.len() {
            fx += p.fx[i];
            fy += p.fy[i];
        }
        if let Some(c) = &self.sys.cruiser {
            if !c.fixed {
                fx += c.force[0];
                fy += c.force[1];
                m += c.mass;
            }
        }
        let w = self.model.gravity * m;
        if w > 0.0 {
            fx.hypot(fy) / w
        } else {
            f64::NAN
        }
    }

    /// The checks that stop a run: non-finite values, runaway overlap, cruiser at a wall.
    pub fn health(&self) -> Result<(), BlowUp> {
        let (time, step, dt) = (self.sys.time, self.steps, self.model.dt);
        let p = &self.sys.particles;
        let sum: f64 = p.x.iter().chain(&p.y).chain(&p.vx).chain(&p.vy).sum();
        let e = self.stats.energies.potential();
        if !sum.is_finite() || !e.is_finite() {
            let bad = (0..p.len()).find(|&i| {
                !(p.x[i].is_finite()
                    && p.y[i].is_finite()
                    && p.vx[i].is_finite()
                    && p.vy[i].is_finite())
            });
            let what = match bad {
                Some(i) => format!(
                    "particle id {} has position ({}, {}), velocity ({}, {})",
                    p.id[i], p.x[i], p.y[i], p.vx[i], p.vy[i]
                ),
                None => format!("potential energy {e}"),
            };
            return Err(BlowUp::NonFinite {
                time,
                step,
                what,
                dt,
            });
        }
        if self.stats.max_overlap > self.max_overlap {
            return Err(BlowUp::Overlap {
                time,
                step,
                overlap: self.stats.max_overlap,
                limit: self.max_overlap,
                dt,
            });
        }
        if let Some(c) = &self.sys.cruiser {
            let ok = c.pos.iter().all(|v| v.is_finite());
            if !ok {
                return Err(BlowUp::NonFinite {
                    time,
                    step,
                    what: format!("cruiser at ({}, {})", c.pos[0], c.pos[1]),
                    dt,
                });
            }
            let h = self.sys.sim_box.half();
            if c.pos[0].abs() + c.radius > h || c.pos[1].abs() + c.radius > h {
                return Err(BlowUp::CruiserAtWall {
                    time,
                    step,
                    x: c.pos[0],
                    y: c.pos[1],
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::detection::native::VerletList;

    /// Every bit of the state, the forces, the cruiser, the stats and the tally.
    fn bits(s: &Simulation) -> Vec<u64> {
        let p = &s.sys.particles;
        let mut v: Vec<u64> = [&p.x, &p.y, &p.vx, &p.vy, &p.fx, &p.fy]
            .iter()
            .flat_map(|a| a.iter().map(|x| x.to_bits()))
            .collect();
        if let Some(c) = &s.sys.cruiser {
            v.extend(
                c.pos
                    .iter()
                    .chain(&c.vel)
                    .chain(&c.force)
                    .map(|x| x.to_bits()),
            );
        }
        if let Some(t) = &s.tally {
            v.extend(
                [t.pair, t.notch, t.cruiser_work, t.partition]
                    .iter()
                    .map(|x| x.to_bits()),
            );
        }
        let e = &s.stats.energies;
        v.extend([e.pair, e.wall, e.cruiser, e.gravity].map(f64::to_bits));
        v.push(s.sys.time.to_bits());
        v
    }

    /// The paper's size: 4000 discs around a notched cruiser, moving fast enough
    /// to re-detect, a few grains pushed into the cruiser as an ejection leaves
    /// them.
    fn paper_sized() -> System {
        use crate::model::cruiser::{Cruiser, Notch};
        let mut sys = crate::model::lattice::jittered_lattice(4100, 5);
        let side = sys.sim_box.side;
        let c = Cruiser::new([0.0, -0.2 * side], 0.1 * side, [0.0, 1.0], Notch::default());
        let p = &sys.particles;
        let keep: Vec<bool> = (0..p.len())
            .map(|i| (p.x[i] - c.pos[0]).hypot(p.y[i] - c.pos[1]) > c.radius)
            .collect();
        sys.particles.retain(|i| keep[i]);
        let p = &mut sys.particles;
        for i in 0..p.len() {
            p.vx[i] = 0.3 * ((i % 7) as f64 - 3.0) / 3.0;
            p.vy[i] = 0.2 * ((i % 5) as f64 - 2.0) / 2.0;
        }
        for k in 0..4 {
            p.x[50 * k] = c.pos[0] + 0.4 * k as f64 - 0.6;
            p.y[50 * k] = c.pos[1] - c.radius + 1.5;
        }
        sys.cruiser = Some(c);
        sys
    }

    #[test]
    fn two_threads_give_the_same_bits_as_one() {
        // At the paper's size (the split from `PairTable::PARALLEL_MIN`), both
        // backends, the energy tally on, observed steps and run lengths that are
        // not multiples of each other; and a large packing, sorted and not.
        use crate::engine::detection::rapier::{RapierDetector, RapierMode};
        let model = ModelParams::default();
        let pool = |k: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .unwrap()
        };
        // The protocol's storage order is random in space: shuffled, the
        // two-thread segments sort it (and must give the same bits).
        let shuffled = || {
            let mut sys = paper_sized();
            let n = sys.particles.len();
            let order: Vec<usize> = (0..n).map(|k| (k * 2654435761) % n).collect();
            let mut seen = vec![false; n];
            order.iter().for_each(|&i| seen[i] = true);
            assert!(seen.iter().all(|&b| b), "not a permutation");
            sys.particles.permute(&order);
            sys
        };
        for (rapier, shuffle) in [(false, false), (true, false), (false, true), (true, true)] {
            // `all_pairs`: the pair kernel on the whole list, not the kept pairs.
            let run = |threads: usize, all_pairs: bool| {
                pool(threads).install(|| {
                    let sys = if shuffle { shuffled() } else { paper_sized() };
                    let det: Box<dyn Detector> = if rapier {
                        Box::new(RapierDetector::new(
                            &sys,
                            RapierMode::Amortised { skin: 0.6 },
                        ))
                    } else {
                        Box::new(VerletList::new(0.3))
                    };
                    let mut s = Simulation::new(sys, model.clone(), det);
                    s.check_every = 37;
                    s.tally = Some(Tally::default());
                    if all_pairs {
                        s.pair_skin = None;
                    } else {
                        // Refiltered every few steps in this fast scene.
                        s.pair_skin = Some(0.02);
                    }
                    let mut kept = Vec::new();
                    s.threads = if threads > 1 {
                        StepThreads::Two
                    } else {
                        StepThreads::One
                    };
                    let mut trace = Vec::new();
                    // A run longer than a block, too.
                    for chunk in [1, 150, 3, 250, Simulation::BLOCK + 77] {
                        s.run(chunk).unwrap();
                        trace.push(bits(&s));
                        kept.push((s.kept_pairs(), s.candidates().pairs.len()));
                    }
                    (
                        trace,
                        s.detections(),
                        s.stats,
                        s.split.segments,
                        s.split.sorts,
                        s.split.detections,
                        kept,
                    )
                })
            };
            let (whole, one, two) = (run(1, true), run(1, false), run(2, false));
            // The kept pairs were filtered many times (inside segments too), and
            // the kernel computed fewer pairs than the list holds.
            for (label, r) in [("one", &one), ("two", &two)] {
                let &((last, filters), listed) = r.6.last().unwrap();
                assert!(
                    filters > r.1 + 5,
                    "{label}: {filters} filters, {} detections",
                    r.1
                );
                assert!(
                    last < listed,
                    "{label}: the kernel ran {last} of {listed} pairs"
                );
            }
            assert_eq!(whole.6.last().unwrap().0 .1, 0, "the whole list filtered");
            for (k, (a, b)) in whole.0.iter().zip(&one.0).enumerate() {
                assert!(
                    a == b,
                    "rapier {rapier}, shuffled {shuffle}: kept and all pairs differ after chunk {k}"
                );
            }
            assert!(one.1 >= 3, "the run should re-detect ({})", one.1);
            assert_eq!(one.1, two.1);
            assert_eq!(one.2, two.2);
            // One thread never sorts; two run most steps in sorted segments,
            // and a detection inside one sorts afresh only when the cut blurs.
            assert_eq!(one.3, 0);
            assert!(
                two.3 >= 10 && two.4 >= 1 && two.4 <= two.3,
                "{} segments, {} sorts",
                two.3,
                two.4
            );
            // Some detections fell inside a segment (left, and entered again
            // within the step).
            assert!(two.5 >= 1, "no detection inside a segment");
            for (k, (a, b)) in one.0.iter().zip(&two.0).enumerate() {
                assert!(
                    a == b,
                    "rapier {rapier}, shuffled {shuffle}: one and two threads differ after chunk {k}"
                );
            }
        }
        let mut sys = crate::model::lattice::jittered_lattice(60_000, 5);
        // Fast enough for a few rebuilds in 30 steps.
        for (i, v) in sys.particles.vx.iter_mut().enumerate() {
            *v = if i % 3 == 0 { 2.0 } else { -0.7 };
        }
        for sorted in [false, true] {
            let run = |threads: usize| {
                pool(threads).install(|| {
                    let mut s =
                        Simulation::new(sys.clone(), model.clone(), Box::new(VerletList::new(0.3)));
                    if sorted {
                        s.sort_by_cell();
                    }
                    s.threads = if threads > 1 {
                        StepThreads::Two
                    } else {
                        StepThreads::One
                    };
                    s.run(30).unwrap();
                    let d = s.detections();
                    (bits(&s), d)
                })
            };
            let ((a, da), (b, db)) = (run(1), run(2));
            assert!(da >= 2, "the run should rebuild");
            assert_eq!(da, db);
            assert!(a == b, "sorted {sorted}");
        }
    }

    #[test]
    fn sort_by_cell_keeps_the_state_and_the_dynamics() {
        let sys = crate::model::lattice::jittered_lattice(900, 3);
        let model = ModelParams::default();
        let mk = |s: System| Simulation::new(s, model.clone(), Box::new(VerletList::new(0.3)));
        let mut a = mk(sys.clone());
        let mut b = mk(sys.clone());
        let order = b.sort_by_cell();
        assert_ne!(
            order,
            (0..order.len()).collect::<Vec<_>>(),
            "the lattice is not in cell order"
        );
        // Same particles, same values, only the storage order differs.
        for (k, &i) in order.iter().enumerate() {
            let (p, q) = (&a.sys.particles, &b.sys.particles);
            assert_eq!(p.id[i], q.id[k]);
            assert_eq!(p.x[i].to_bits(), q.x[k].to_bits());
            assert_eq!(p.vy[i].to_bits(), q.vy[k].to_bits());
            assert_eq!(p.fy[i].to_bits(), q.fy[k].to_bits());
        }
        b.sort_on_rebuild = true;
        a.run(2000).unwrap();
        b.run(2000).unwrap();
        assert!(b.detections() > 2, "the run should rebuild (and re-sort)");
        // Different summation order: agreement to rounding, matched by id.
        let (p, q) = (&a.sys.particles, &b.sys.particles);
        let (oa, ob) = (p.order_by_id(), q.order_by_id());
        let mut worst: f64 = 0.0;
        for (&i, &k) in oa.iter().zip(&ob) {
            assert_eq!(p.id[i], q.id[k]);
            worst = worst
                .max((p.x[i] - q.x[k]).abs())
                .max((p.y[i] - q.y[k]).abs());
        }
        assert!(worst < 1e-9, "sorted and unsorted runs differ by {worst}");
    }
}
