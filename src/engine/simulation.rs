//! The time step: velocity Verlet (kick-drift-kick) over the shared force loop.
//!
//! One step, top to bottom:
//! 1. half kick   `v += F / m * dt/2`   (particles, and the cruiser unless held)
//! 2. drift       `x += v * dt`
//! 3. detect      the backend refreshes the contact candidates if needed
//! 4. forces      `F(x(t+dt), v(t+dt/2))`: damping sees the half-step
//!    velocity, as in LAMMPS
//! 5. half kick   `v += F / m * dt/2`
//!
//! Every [`Simulation::check_every`] steps the force pass also sums the energy
//! terms (same arithmetic for the forces, so observing never changes a trajectory)
//! and a health check stops the run on NaN, runaway overlap or a cruiser at a wall.

use crate::detection::{Detector, Moved};
use crate::forces::{
    accumulate, forces_only_prepared, kick_drift_pass, Candidates, Energies, LawContext, PairTable,
    SumSink,
};
use crate::friction::FrictionState;
use crate::params::ModelParams;
use crate::system::System;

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

/// Storage order by cell: row-major cells of width ~1.7 (the native cell list's
/// size for the paper's discs), ascending storage index within a cell.
pub fn cell_order(sys: &System) -> Vec<usize> {
    let p = &sys.particles;
    let side = sys.sim_box.side;
    let half = sys.sim_box.half();
    let range = p.max_diameter().max(1e-9) + 0.3;
    let nc = ((side / range).floor() as usize).clamp(1, 1 << 15);
    let w = side / nc as f64;
    let cell = |v: f64| (((v + half) / w).floor().max(0.0) as usize).min(nc - 1);
    let key: Vec<usize> = (0..p.len())
        .map(|i| cell(p.y[i]) * nc + cell(p.x[i]))
        .collect();
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| key[i]);
    order
}

/// A system, its model, a detection backend and the integrator state.
pub struct Simulation {
    /// The state being integrated.
    pub sys: System,
    /// The model parameters (validated).
    pub model: ModelParams,
    ctx: LawContext,
    detector: Box<dyn Detector>,
    cand: Candidates,
    table: PairTable,
    table_valid: bool,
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
    forces_in_acc: bool,
    /// Rotation and tangential history; `None` in frictionless scenes.
    pub friction: Option<FrictionState>,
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
        };
        if s.model.friction.is_on() {
            s.friction = Some(FrictionState::new(s.model.friction, &s.sys));
        }
        s.detector.update(&s.sys, &mut s.cand);
        if let Some(f) = &mut s.friction {
            f.remap(&s.sys, &s.cand);
        }
        s.compute_forces::<true>();
        s.add_friction(false);
        s
    }

    /// Let the detector refresh the candidates; a rebuild invalidates the pair table.
    #[inline]
    fn detect(&mut self) {
        self.detect_moved(None);
    }

    /// [`Simulation::detect`], with the displacement summary of the drift pass if
    /// it made one. Returns whether the storage was reordered.
    #[inline]
    fn detect_moved(&mut self, moved: Option<Moved>) -> bool {
        let rebuilt = match moved {
            Some(m) => self.detector.update_moved(&self.sys, &mut self.cand, m),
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

    /// Current contact candidates.
    pub fn candidates(&self) -> &Candidates {
        &self.cand
    }

    /// Positions were changed by hand: re-detect and recompute forces now.
    pub fn positions_changed(&mut self) {
        self.detector.invalidate();
        self.detect();
        self.compute_forces::<true>();
        self.add_friction(false);
    }

    /// Bodies were moved by a small step (e.g. a minimiser): let the detector
    /// decide whether to re-detect, then recompute forces.
    pub fn refresh_forces(&mut self) {
        self.detect();
        self.compute_forces::<true>();
        self.add_friction(false);
    }

    /// Replace the model (e.g. switch gravity on) and recompute forces.
    pub fn set_model(&mut self, model: ModelParams) {
        self.ctx = LawContext::new(&model);
        self.model = model;
        self.table_valid = false;
        self.compute_forces::<true>();
        self.add_friction(false);
    }

    /// One velocity-Verlet step (see the module doc).
    #[inline]
    pub fn step(&mut self) {
        self.step_deferred(false, false);
        self.particle_half_kick(self.model.dt);
    }

    /// One step without the particles' closing half kick (friction and cruiser get
    /// theirs). `pending`: the previous step's closing particle half kick was
    /// deferred to this step's drift pass. `defer`: this step's will be (so its
    /// forces may stay in the pair kernel's accumulators).
    #[inline]
    fn step_deferred(&mut self, pending: bool, defer: bool) {
        let dt = self.model.dt;
        let (mut rows_ready, moved) = self.kick_drift(dt, pending);
        if self.detect_moved(moved) {
            rows_ready = false;
        }
        self.steps += 1;
        if self.steps.is_multiple_of(self.check_every) {
            self.compute_forces::<true>();
        } else {
            self.compute_forces_fast(rows_ready, defer && self.friction.is_none());
        }
        self.add_friction(true);
        if let Some(f) = &mut self.friction {
            f.half_kick(dt);
        }
        if let Some(c) = &mut self.sys.cruiser {
            if !c.fixed {
                let s = 0.5 * dt / c.mass;
                c.vel[0] += s * c.force[0];
                c.vel[1] += s * c.force[1];
            }
        }
        self.sys.time += dt;
    }

    /// Run `n` steps, stopping at the first failed health check.
    ///
    /// Between two steps nobody looks at the velocities, so the particles' closing
    /// half kick `v += s F` of a step is deferred into the next step's drift pass,
    /// which then adds `s F` twice in the same order (`(v + s F) + s F`): the same
    /// bits, one pass over the particles fewer. It is not deferred after the last
    /// step, before a health check, or with friction. A deferred step's forces stay
    /// in the pair kernel's accumulators, where the drift pass reads them (`p.fx`,
    /// `p.fy` are stale until the end of the run).
    pub fn run(&mut self, n: u64) -> Result<(), BlowUp> {
        let mut pending = false;
        for k in 0..n {
            let check = (self.steps + 1).is_multiple_of(self.check_every);
            let defer = !(check || k + 1 == n || self.friction.is_some());
            self.step_deferred(pending, defer);
            if !defer {
                self.particle_half_kick(self.model.dt);
            }
            pending = defer;
            if check {
                self.health()?;
            }
        }
        Ok(())
    }

    /// The particles' part of the closing half kick.
    fn particle_half_kick(&mut self, dt: f64) {
        fn kick(h: f64, vx: &mut [f64], vy: &mut [f64], fx: &[f64], fy: &[f64], inv_m: &[f64]) {
            let n = vx.len();
            let (vy, fx, fy, inv_m) = (&mut vy[..n], &fx[..n], &fy[..n], &inv_m[..n]);
            for i in 0..n {
                let s = h * inv_m[i];
                vx[i] += s * fx[i];
                vy[i] += s * fy[i];
            }
        }
        let h = 0.5 * dt;
        let p = &mut self.sys.particles;
        let n = p.len();
        let (vx, vy) = (&mut p.vx[..n], &mut p.vy[..n]);
        let (fx, fy, inv_m) = (&p.fx[..n], &p.fy[..n], &p.inv_m[..n]);
        if PairTable::parallel(n) {
            // Element-wise: the same bits on any number of threads.
            let k = n / 2;
            let ((vx0, vx1), (vy0, vy1)) = (vx.split_at_mut(k), vy.split_at_mut(k));
            let ((fx0, fx1), (fy0, fy1)) = (fx.split_at(k), fy.split_at(k));
            let (m0, m1) = inv_m.split_at(k);
            rayon::join(
                || kick(h, vx0, vy0, fx0, fy0, m0),
                || kick(h, vx1, vy1, fx1, fy1, m1),
            );
        } else {
            kick(h, vx, vy, fx, fy, inv_m);
        }
    }

    /// Half kick then drift, in one pass over the particles (the same arithmetic as
    /// [`Simulation::half_kick`] followed by a drift), fused with the detector's
    /// displacement summary and the pair kernel's rows (see
    /// [`forces::kick_drift_pass`](crate::forces)). Returns whether the rows are
    /// ready and the summary, if the detector takes one.
    /// `pending`: first complete the previous step's deferred particle half kick.
    fn kick_drift(&mut self, dt: f64, pending: bool) -> (bool, Option<Moved>) {
        if let Some(f) = &mut self.friction {
            f.half_kick(dt);
            f.drift(&mut self.sys, dt);
        }
        let h = 0.5 * dt;
        let n = self.sys.particles.len();
        let refs = self.detector.reference(n);
        let out = kick_drift_pass(
            &mut self.sys.particles,
            h,
            dt,
            self.ctx.g,
            pending,
            self.forces_in_acc,
            &mut self.table,
            refs,
        );
        self.forces_in_acc = false;
        if let Some(c) = &mut self.sys.cruiser {
            if !c.fixed {
                let s = h / c.mass;
                c.vel[0] += s * c.force[0];
                c.vel[1] += s * c.force[1];
                c.pos[0] += dt * c.vel[0];
                c.pos[1] += dt * c.vel[1];
            }
        }
        out
    }

    /// The force pass without energies ([`forces::forces_only`](crate::forces::forces_only)).
    /// `keep_in_acc`: the forces may stay in the kernel's accumulators (for the
    /// next drift pass; see [`Simulation::run`]).
    fn compute_forces_fast(&mut self, rows_ready: bool, keep_in_acc: bool) {
        let n = self.sys.particles.len();
        if !self.table_valid || !self.table.fits(&self.cand, n, self.ctx.eps) {
            self.table
                .build(&self.cand, &self.sys.particles.d, self.ctx.eps);
            self.table_valid = true;
        }
        let p = &mut self.sys.particles;
        let mut fx = std::mem::take(&mut p.fx);
        let mut fy = std::mem::take(&mut p.fy);
        let (fc, in_acc) = forces_only_prepared(
            &self.sys,
            &self.cand,
            &mut self.table,
            &self.ctx,
            &mut fx,
            &mut fy,
            rows_ready,
            keep_in_acc,
        );
        self.forces_in_acc = in_acc;
        self.sys.particles.fx = fx;
        self.sys.particles.fy = fy;
        if let Some(c) = &mut self.sys.cruiser {
            c.force = fc;
        }
    }

    fn compute_forces<const E: bool>(&mut self) {
        if !E {
            self.compute_forces_fast(false, false);
            return;
        }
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
    }

    /// Add the tangential forces and torques (frictional scenes only). `advance`:
    /// this is the step's force evaluation, so the contact histories move on.
    fn add_friction(&mut self, advance: bool) {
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
            self.compute_forces::<true>();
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
    use crate::detection::native::VerletList;

    #[test]
    fn two_threads_give_the_same_bits_as_one() {
        // Above `PairTable::PARALLEL_MIN`: the drift pass, the unpacking and the half
        // kick split in two (any storage order), the pair loop too when sorted.
        let mut sys = crate::bench::scaling_system(60_000, 5);
        // Fast enough for a few rebuilds in 30 steps.
        for (i, v) in sys.particles.vx.iter_mut().enumerate() {
            *v = if i % 3 == 0 { 2.0 } else { -0.7 };
        }
        let model = ModelParams::default();
        for sorted in [false, true] {
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut s =
                        Simulation::new(sys.clone(), model.clone(), Box::new(VerletList::new(0.3)));
                    if sorted {
                        s.sort_by_cell();
                    }
                    s.run(30).unwrap();
                    let d = s.detections();
                    (s.sys, d)
                })
            };
            let ((a, da), (b, db)) = (run(1), run(2));
            assert!(da >= 2, "the run should rebuild");
            assert_eq!(da, db);
            let (p, q) = (&a.particles, &b.particles);
            for i in 0..p.len() {
                for (u, v) in [(p.x[i], q.x[i]), (p.y[i], q.y[i]), (p.vx[i], q.vx[i])] {
                    assert_eq!(u.to_bits(), v.to_bits(), "particle {i}, sorted {sorted}");
                }
                assert_eq!(p.fy[i].to_bits(), q.fy[i].to_bits());
            }
        }
    }

    #[test]
    fn sort_by_cell_keeps_the_state_and_the_dynamics() {
        let sys = crate::bench::scaling_system(900, 3);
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
