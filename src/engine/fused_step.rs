//! The optimised implementation of [`Simulation::step`]: [`Simulation::run`].
//!
//! It takes exactly the steps of the reference step of [`crate::engine::simulation`]
//! (half kick, drift, detect, forces, half kick) with the same arithmetic, so the
//! same bits (`tests::run_is_bit_identical_to_the_reference_step`), fused for speed:
//! - the half kick and the drift are one pass over the particles
//!   ([`kick_drift_pass`]), which also fills the pair kernel's rows and the
//!   detector's displacement summary;
//! - the forces come from the fast pass ([`forces_only_prepared`]: pair table,
//!   branch-free kernel, AVX2 where available) except at observed steps, where the
//!   law loop also sums the energies;
//! - between two steps nobody looks at the velocities, so a step's closing particle
//!   half kick is deferred into the next step's drift pass, and its forces may stay
//!   in the kernel's accumulators.

use crate::engine::detection::detector::{Detector, Moved};
use crate::engine::forces::fast_pass::{forces_only_prepared, FastOut};
use crate::engine::forces::kick_drift::kick_drift_pass;
use crate::engine::simulation::{BlowUp, Simulation};
use crate::engine::split_order::{SplitOrder, Stored};
use crate::engine::step_threads::Probe;
use crate::engine::team::Team;

impl Simulation {
    /// One step without the particles' closing half kick (friction and cruiser get
    /// theirs). `pending`: the previous step's closing particle half kick was
    /// deferred to this step's drift pass. `defer`: this step's will be (so its
    /// forces may stay in the pair kernel's accumulators). With a `team`: on two
    /// threads.
    /// Returns whether the closing half kick was deferred after all (not when a
    /// detection ended a two-thread segment for good: the next may start only
    /// from forces in the particles).
    #[inline]
    fn step_deferred(&mut self, pending: bool, mut defer: bool, team: Option<&Team>) -> bool {
        let dt = self.model.dt;
        let (mut rows_ready, moved) = self.kick_drift(dt, pending, team);
        if self.split.active {
            // The detector works in the original order: a step that may detect
            // ends the segment (the summary is a maximum, the same in any order).
            let moved = moved.expect("a segment's drift pass summarises the displacements");
            if self.detector.needs_update(&self.sys, moved) {
                self.leave_split_order(team);
                self.split.detections += 1;
                rows_ready = false;
                self.detect_moved(Some(moved), team);
                // Back into a segment's order for the force pass (which
                // recomputes every force, so the stale ones moved along do not
                // matter); if it cannot, the step ends the segment.
                if self.split_order_possible() {
                    self.enter_split_order(team);
                } else {
                    defer = false;
                }
            }
        } else if self.detect_moved(moved, team) {
            rows_ready = false;
        }
        self.steps += 1;
        let power = if self.steps.is_multiple_of(self.check_every) {
            self.compute_forces(true)
        } else {
            self.compute_forces_fast(rows_ready, defer && self.friction.is_none(), team)
        };
        self.add_friction(true);
        self.tally_step(dt, power);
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
        defer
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
    ///
    /// The steps run on two threads where [`Simulation::threads`] allows it and
    /// it pays: in blocks of at most [`Simulation::BLOCK`] steps, each on one
    /// thread or on two (a [`Team`] with a helper from the rayon pool), the
    /// faster of the two as measured on the previous blocks (wall time per step,
    /// tried again now and then, [`Probe`]: on a loaded machine a
    /// second thread may cost more than it saves). Element-wise passes and an
    /// owner-computes pair loop: the same bits on one thread or two, and block
    /// boundaries change nothing either (a block ends with the closing half
    /// kick a deferred one would have added).
    pub fn run(&mut self, n: u64) -> Result<(), BlowUp> {
        let mut left = n;
        while left > 0 {
            let block = left.min(Self::BLOCK);
            self.on_threads(block, |s, team| (s.run_block(block, team), block))?;
            left -= block;
        }
        Ok(())
    }

    /// Run `work`, a block of at most `block` steps that returns how many it
    /// took, on one thread or on two (with a [`Team`]) as
    /// [`Simulation::threads`] allows and the probe finds faster (see
    /// [`Simulation::run`]); `work` must give the same bits either way.
    pub fn on_threads<R: Send>(
        &mut self,
        block: u64,
        work: impl FnOnce(&mut Self, Option<&Team>) -> (R, u64) + Send,
    ) -> R {
        // A block too short to time (a caller stepping one at a time, a
        // trajectory stride) stays on one thread: the probe could never
        // learn whether two pay, and a fork-join per few steps does not.
        let allowed = block >= Probe::MIN_STEPS && self.threads.two(self.sys.particles.len());
        let two = self.threads.forced() || (allowed && self.probe.choose());
        let t0 = std::time::Instant::now();
        let (r, steps) = if two {
            Team::with_helper(|team| work(self, Some(team)))
        } else {
            work(self, None)
        };
        if allowed {
            self.probe.record(two, t0.elapsed().as_secs_f64(), steps);
        }
        r
    }

    /// [`Simulation::refresh_forces`] for a minimiser, on the fast pass: the
    /// same detection and the same forces, bit for bit, and the largest relative
    /// overlap of any kind (pairs, walls, cruiser), which the law loop would put
    /// in [`Simulation::stats`] (`max(max_overlap, max_cruiser_overlap)`, to the
    /// bit). The energies are not summed: `stats` is left as it was. With a
    /// `team`: on two threads. Not inside [`Simulation::run`].
    pub fn refresh_forces_watched(&mut self, team: Option<&Team>) -> f64 {
        debug_assert!(!self.forces_in_acc && !self.split.active);
        self.detect_moved(None, None);
        self.ensure_table();
        let out = self.fast_pass(false, false, false, true, team);
        self.add_friction(false);
        out.worst[0].max(out.worst[1])
    }

    /// Whether this simulation's two-thread blocks run in [`SplitOrder`]
    /// segments: where the split pair kernel runs (AVX2, gravity along `-y`),
    /// the detector gives the drift pass its reference (so that it need not see
    /// the particles at every step), and in frictionless scenes (the tangential
    /// history is kept by storage index).
    fn split_order_possible(&self) -> bool {
        #[cfg(target_arch = "x86_64")]
        let kernel = self.ctx.tilt.is_none() && std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let kernel = false;
        kernel
            && self.friction.is_none()
            && !self.forces_in_acc
            && self.detector.reference(self.sys.particles.len()).is_some()
    }

    /// The parts of the simulation a [`SplitOrder`] sorts.
    fn stored(&mut self) -> (&mut SplitOrder, Stored<'_>, &dyn Detector) {
        let st = Stored {
            particles: &mut self.sys.particles,
            side: self.sys.sim_box.side,
            cand: &mut self.cand,
            table: &mut self.table,
            tally_region: self.tally.is_some().then_some(&mut self.tally_region),
        };
        (&mut self.split, st, &*self.detector)
    }

    /// Start a [`SplitOrder`] segment (see [`Simulation::split_order_possible`]).
    fn enter_split_order(&mut self, team: Option<&Team>) {
        debug_assert!(!self.forces_in_acc);
        let n = self.sys.particles.len();
        self.ensure_table();
        let (split, st, detector) = self.stored();
        let reference = detector
            .reference(n)
            .expect("a segment needs the detector's reference");
        split.enter(st, reference, detector.list_in_space(), team);
    }

    /// End the [`SplitOrder`] segment.
    fn leave_split_order(&mut self, team: Option<&Team>) {
        debug_assert!(!self.forces_in_acc);
        let (split, st, _) = self.stored();
        split.leave(st, team);
    }

    /// Most steps [`Simulation::run`] takes in one block (one choice of threads).
    pub const BLOCK: u64 = 500;

    /// `n` steps of [`Simulation::run`] (with a `team`: on two threads).
    ///
    /// On two threads the steps between two checked steps run in the storage
    /// order of a [`SplitOrder`] segment (each thread's particles contiguous),
    /// which ends before a checked step, a detection and the block's end.
    fn run_block(&mut self, n: u64, team: Option<&Team>) -> Result<(), BlowUp> {
        let sorted = team.is_some() && self.split_order_possible();
        let ce = self.check_every;
        let mut pending = false;
        for k in 0..n {
            let step = self.steps + 1;
            let check = step.is_multiple_of(ce);
            if sorted && !pending && !check && !self.split.active {
                // Steps before the next checked one, within the block.
                let room = (n - k).min(step.div_ceil(ce) * ce - step);
                if room >= SplitOrder::MIN_STEPS && self.split_order_possible() {
                    self.enter_split_order(team);
                }
            }
            // The last step of a segment closes with the particles' half kick.
            let last = k + 1 == n || (self.split.active && (step + 1).is_multiple_of(ce));
            let defer = !(check || last || self.friction.is_some());
            let defer = self.step_deferred(pending, defer, team);
            if !defer {
                self.particle_half_kick(self.model.dt, team);
                if self.split.active && last {
                    self.leave_split_order(team);
                }
            }
            pending = defer;
            if check {
                if let Err(e) = self.health() {
                    self.settle_tally();
                    return Err(e);
                }
            }
        }
        self.settle_tally();
        Ok(())
    }

    /// The particles' part of the closing half kick (with a `team`: on two
    /// threads).
    fn particle_half_kick(&mut self, dt: f64, team: Option<&Team>) {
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
        if let Some(team) = team {
            // Element-wise: the same bits on any number of threads.
            let k = n / 2;
            let ((vx0, vx1), (vy0, vy1)) = (vx.split_at_mut(k), vy.split_at_mut(k));
            let ((fx0, fx1), (fy0, fy1)) = (fx.split_at(k), fy.split_at(k));
            let (m0, m1) = inv_m.split_at(k);
            team.join(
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
    /// [`forces::kick_drift_pass`](crate::engine::forces)). Returns whether the rows are
    /// ready and the summary, if the detector takes one.
    /// `pending`: first complete the previous step's deferred particle half kick.
    /// With a `team`: on two threads.
    fn kick_drift(&mut self, dt: f64, pending: bool, team: Option<&Team>) -> (bool, Option<Moved>) {
        if let Some(f) = &mut self.friction {
            f.half_kick(dt);
            f.drift(&mut self.sys, dt);
        }
        let h = 0.5 * dt;
        let n = self.sys.particles.len();
        // In a segment, the reference in the segment's order.
        let refs = if self.split.active {
            Some((&self.split.ref_x[..], &self.split.ref_y[..]))
        } else {
            self.detector.reference(n)
        };
        let (rows_ready, moved, kept_moved) = kick_drift_pass(
            &mut self.sys.particles,
            h,
            dt,
            self.ctx.g,
            pending,
            self.forces_in_acc,
            &mut self.table,
            refs,
            team,
        );
        self.forces_in_acc = false;
        // For this step's force pass only (see `compute_forces_fast`).
        self.kept_moved = kept_moved;
        if let Some(c) = &mut self.sys.cruiser {
            if !c.fixed {
                let s = h / c.mass;
                c.vel[0] += s * c.force[0];
                c.vel[1] += s * c.force[1];
                c.pos[0] += dt * c.vel[0];
                c.pos[1] += dt * c.vel[1];
            }
        }
        (rows_ready, moved)
    }

    /// Build the pair table for the current candidates if it is not.
    fn ensure_table(&mut self) {
        let n = self.sys.particles.len();
        if !self.table_valid || !self.table.fits(&self.cand, n, self.ctx.eps) {
            self.table
                .build(&self.cand, &self.sys.particles.d, self.ctx.eps);
            self.table_valid = true;
        }
    }

    /// The force pass without energies ([`forces::forces_only`](crate::engine::forces::forces_only)).
    /// `keep_in_acc`: the forces may stay in the kernel's accumulators (for the
    /// next drift pass; see [`Simulation::run`]). Returns the dashpots' dissipated
    /// power `[pair, notch]` (the pair part only when [`Simulation::tally`] is on).
    /// With a `team`: on two threads.
    fn compute_forces_fast(
        &mut self,
        rows_ready: bool,
        keep_in_acc: bool,
        team: Option<&Team>,
    ) -> [f64; 2] {
        self.ensure_table();
        // The kernel on the pairs near enough to touch (the same bits), checked
        // against this step's drift-pass summary.
        let moved = self.kept_moved.take();
        // (Tilted gravity takes the portable kernel, which runs the whole list.)
        if let (Some(skin), None) = (self.pair_skin, self.ctx.tilt) {
            let n = self.sys.particles.len();
            self.table.arm_kept(&self.cand, n, skin, moved);
        }
        let out = self.fast_pass(rows_ready, keep_in_acc, self.tally.is_some(), false, team);
        self.forces_in_acc = out.in_acc;
        [out.power_pair, out.power_notch]
    }

    /// [`forces_only_prepared`] on this simulation's table (built), into the
    /// particles' force arrays and the cruiser's force.
    fn fast_pass(
        &mut self,
        rows_ready: bool,
        keep_in_acc: bool,
        tally: bool,
        watch: bool,
        team: Option<&Team>,
    ) -> FastOut {
        let p = &mut self.sys.particles;
        let mut fx = std::mem::take(&mut p.fx);
        let mut fy = std::mem::take(&mut p.fy);
        let out = forces_only_prepared(
            &self.sys,
            &self.cand,
            &mut self.table,
            &self.ctx,
            &mut fx,
            &mut fy,
            rows_ready,
            keep_in_acc,
            tally,
            watch,
            team,
        );
        self.sys.particles.fx = fx;
        self.sys.particles.fy = fy;
        if let Some(c) = &mut self.sys.cruiser {
            c.force = out.fc;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::engine::detection::native::VerletList;
    use crate::engine::simulation::Simulation;
    use crate::model::cruiser::{Cruiser, Notch};
    use crate::model::friction::FrictionModel;
    use crate::model::lattice::jittered_lattice;
    use crate::model::params::ModelParams;
    use crate::model::system::System;

    /// A lattice packing with a notched cruiser, particles moving, some shifted
    /// deep into the body as an ejection leaves them, a few in the notch.
    fn scene() -> System {
        let mut sys = jittered_lattice(1600, 4);
        let c = Cruiser::new([-6.0, 0.0], 7.56, [1.0, 0.0], Notch::default());
        let (cx, cy, r) = (c.pos[0], c.pos[1], c.radius);
        let p = &sys.particles;
        let inside: Vec<bool> = (0..p.len())
            .map(|i| (p.x[i] - cx).hypot(p.y[i] - cy) < r)
            .collect();
        sys.particles.retain(|i| !inside[i]);
        let p = &mut sys.particles;
        for i in 0..p.len() {
            p.vx[i] = 0.02 * ((i % 7) as f64 - 3.0);
            p.vy[i] = 0.015 * ((i % 5) as f64 - 2.0);
        }
        // Three grains where a shift puts them, one in the pocket.
        for (k, (u, w)) in [(-1.5, 0.0), (-2.0, 0.9), (-5.5, -0.6), (6.6, 0.1)]
            .into_iter()
            .enumerate()
        {
            p.x[10 * k] = cx + u;
            p.y[10 * k] = cy + w;
        }
        sys.cruiser = Some(c);
        sys
    }

    fn bits(s: &Simulation) -> Vec<u64> {
        let p = &s.sys.particles;
        let mut v: Vec<u64> = [&p.x, &p.y, &p.vx, &p.vy, &p.fx, &p.fy]
            .iter()
            .flat_map(|a| a.iter().map(|x| x.to_bits()))
            .collect();
        let c = s.sys.cruiser.as_ref().unwrap();
        v.extend(
            c.pos
                .iter()
                .chain(&c.vel)
                .chain(&c.force)
                .map(|x| x.to_bits()),
        );
        v.push(s.sys.time.to_bits());
        v
    }

    #[test]
    fn short_runs_stay_on_one_thread_and_leave_the_probe_alone() {
        use crate::engine::step_threads::{Probe, StepThreads};
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let sys = jittered_lattice(2500, 5);
            let mut s =
                Simulation::new(sys, ModelParams::default(), Box::new(VerletList::new(0.3)));
            assert!(matches!(s.threads, StepThreads::Pool) && s.threads.two(2500));
            // Stepping a few at a time (the LAMMPS cross-check steps one by one).
            for _ in 0..30 {
                s.run(Probe::MIN_STEPS - 1).unwrap();
            }
            assert_eq!(
                s.probe,
                Probe::default(),
                "a short block was timed or forked"
            );
            // A block long enough to time is given to the probe.
            s.run(Probe::MIN_STEPS).unwrap();
            assert_ne!(s.probe, Probe::default());
        });
    }

    #[test]
    fn run_is_bit_identical_to_the_reference_step() {
        let frictional = ModelParams {
            friction: FrictionModel::uniform(0.3),
            ..ModelParams::default()
        };
        // The kept pairs too (refiltered every few steps in this scene).
        let cases = [(ModelParams::default(), None), (frictional, None)];
        let kept = cases.clone().map(|(m, _)| (m, Some(0.02)));
        for (model, pair_skin) in cases.into_iter().chain(kept) {
            let mk = || {
                let mut s = Simulation::new(scene(), model.clone(), Box::new(VerletList::new(0.3)));
                // Observed steps inside the run, and a run length that is not a
                // multiple of the observation interval.
                s.check_every = 37;
                s.pair_skin = pair_skin;
                s
            };
            let (mut fused, mut reference) = (mk(), mk());
            for chunk in [1, 250, 3, 500] {
                fused.run(chunk).unwrap();
                for _ in 0..chunk {
                    reference.step();
                }
                assert_eq!(fused.steps, reference.steps);
                assert_eq!(fused.detections(), reference.detections());
                assert!(
                    bits(&fused) == bits(&reference),
                    "fused and reference steps differ after {} steps (friction {})",
                    fused.steps,
                    model.friction.is_on()
                );
                assert_eq!(fused.stats, reference.stats);
            }
            assert!(fused.detections() > 3, "the run should re-detect");
        }
    }
}
