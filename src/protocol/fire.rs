//! Protocol step 3: overlap removal by FIRE minimisation of the elastic energy
//! (Bitzek et al., PRL 97, 170201 (2006)), at g = 0, damping off, cruiser held.
//!
//! Each FIRE step: semi-implicit Euler `v += F/m dt; x += v dt` with the FIRE mix
//! `v <- (1 - alpha) v + alpha |v| F/|F|` while the power `P = F.v` is positive;
//! on `P <= 0` the velocities are zeroed, `dt` shrinks and `alpha` resets.

use crate::engine::simulation::Simulation;
use crate::engine::team::Team;
use crate::io::scenario::FireSpec;

/// What a minimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FireReport {
    /// FIRE steps taken.
    pub steps: u64,
    /// Largest overlap left (length).
    pub max_overlap: f64,
    /// Elastic energy left.
    pub energy: f64,
    /// Whether the overlap tolerance was reached.
    pub converged: bool,
}

/// Minimise the elastic energy of `sim` (whose model should have g = 0 and no
/// damping) until no overlap exceeds `spec.overlap_tolerance`. Velocities are
/// zero on return.
///
/// Each step's forces come from the fast pass with the overlap watch
/// ([`Simulation::refresh_forces_watched`]: the law loop's forces and largest
/// overlap, bit for bit), in blocks on one thread or two as the simulation's
/// probe chooses ([`Simulation::on_threads`]); the power and norms are summed
/// in particle order on one thread, the rest is element-wise. So the steps are
/// those of [`reference`], the law-loop minimiser, bit for bit
/// (`tests/fire.rs`: `minimise_is_the_reference_bit_for_bit`).
pub fn minimise(sim: &mut Simulation, spec: &FireSpec) -> FireReport {
    let mut st = Fire::new(sim, spec);
    let mut worst = sim.refresh_forces_watched(None);
    while st.steps < spec.max_steps && worst > spec.overlap_tolerance {
        let block = (spec.max_steps - st.steps).min(Simulation::BLOCK);
        worst = sim.on_threads(block, |sim, team| {
            let before = st.steps;
            let w = st.block(sim, spec, block, worst, team);
            (w, st.steps - before)
        });
    }
    finish(sim, spec, st.steps)
}

/// The energies summed (one law-loop pass), the velocities zeroed and the report.
fn finish(sim: &mut Simulation, spec: &FireSpec, steps: u64) -> FireReport {
    // The same forces again (nothing moved), now with the energies; before the
    // velocities are zeroed, so the forces left are the last step's.
    sim.refresh_forces();
    let p = &mut sim.sys.particles;
    p.vx.iter_mut().for_each(|v| *v = 0.0);
    p.vy.iter_mut().for_each(|v| *v = 0.0);
    FireReport {
        steps,
        max_overlap: worst_overlap(sim),
        energy: sim.stats.energies.elastic(),
        converged: worst_overlap(sim) <= spec.overlap_tolerance,
    }
}

/// FIRE's adaptive state between two steps.
struct Fire {
    dt: f64,
    dt_max: f64,
    alpha: f64,
    n_pos: u32,
    steps: u64,
}

impl Fire {
    /// The start: `dt` the model's, the velocities zeroed.
    fn new(sim: &mut Simulation, spec: &FireSpec) -> Self {
        let dt0 = sim.model.dt;
        let p = &mut sim.sys.particles;
        p.vx.iter_mut().for_each(|v| *v = 0.0);
        p.vy.iter_mut().for_each(|v| *v = 0.0);
        Self {
            dt: dt0,
            dt_max: spec.dt_max_factor * dt0,
            alpha: spec.alpha0,
            n_pos: 0,
            steps: 0,
        }
    }

    /// At most `n` steps from forces whose largest overlap is `worst`, stopping
    /// at the tolerance; returns the largest overlap after the last.
    fn block(
        &mut self,
        sim: &mut Simulation,
        spec: &FireSpec,
        n: u64,
        mut worst: f64,
        team: Option<&Team>,
    ) -> f64 {
        for _ in 0..n {
            if worst <= spec.overlap_tolerance {
                break;
            }
            self.step(sim, spec, team);
            worst = sim.refresh_forces_watched(team);
        }
        worst
    }

    /// The FIRE update of the velocities and the positions, with the current
    /// forces (the forces at the new positions are the caller's).
    fn step(&mut self, sim: &mut Simulation, spec: &FireSpec, team: Option<&Team>) {
        let p = &mut sim.sys.particles;
        let n = p.len();
        let (x, y, vx, vy) = (&mut p.x[..n], &mut p.y[..n], &mut p.vx[..n], &mut p.vy[..n]);
        let (fx, fy, inv_m) = (&p.fx[..n], &p.fy[..n], &p.inv_m[..n]);
        // Power and norms with the current forces, summed in particle order.
        let (mut pw, mut vn, mut fnorm) = (0.0, 0.0, 0.0);
        for i in 0..n {
            pw += fx[i] * vx[i] + fy[i] * vy[i];
            vn += vx[i] * vx[i] + vy[i] * vy[i];
            fnorm += fx[i] * fx[i] + fy[i] * fy[i];
        }
        // `None`: the velocities restart from zero.
        let mix = if pw > 0.0 {
            let mix = if fnorm > 0.0 {
                self.alpha * (vn / fnorm).sqrt()
            } else {
                0.0
            };
            let keep = 1.0 - self.alpha;
            self.n_pos += 1;
            if self.n_pos > spec.n_delay {
                self.dt = (self.dt * spec.f_inc).min(self.dt_max);
                self.alpha *= spec.f_alpha;
            }
            Some((keep, mix))
        } else {
            self.n_pos = 0;
            self.dt *= spec.f_dec;
            self.alpha = spec.alpha0;
            None
        };
        let dt = self.dt;
        // Element-wise (the same bits on one thread or two): the mix (or the
        // restart), the kick and the drift.
        let update = |x: &mut [f64], y: &mut [f64], vx: &mut [f64], vy: &mut [f64], off: usize| {
            let m = x.len();
            let (y, vx, vy) = (&mut y[..m], &mut vx[..m], &mut vy[..m]);
            let (fx, fy, inv_m) = (&fx[off..off + m], &fy[off..off + m], &inv_m[off..off + m]);
            for i in 0..m {
                let (mut u, mut w) = match mix {
                    Some((keep, mix)) => (keep * vx[i] + mix * fx[i], keep * vy[i] + mix * fy[i]),
                    None => (0.0, 0.0),
                };
                u += dt * fx[i] * inv_m[i];
                w += dt * fy[i] * inv_m[i];
                vx[i] = u;
                vy[i] = w;
                x[i] += dt * u;
                y[i] += dt * w;
            }
        };
        let k = n / 2;
        let (x0, x1) = x.split_at_mut(k);
        let (y0, y1) = y.split_at_mut(k);
        let (vx0, vx1) = vx.split_at_mut(k);
        let (vy0, vy1) = vy.split_at_mut(k);
        Team::both(
            team,
            || update(x0, y0, vx0, vy0, 0),
            || update(x1, y1, vx1, vy1, k),
        );
        self.steps += 1;
    }
}

/// The minimiser as first written, on the law loop at every step: the
/// reference [`minimise`] is tested against.
pub fn reference(sim: &mut Simulation, spec: &FireSpec) -> FireReport {
    let dt0 = sim.model.dt;
    let dt_max = spec.dt_max_factor * dt0;
    let mut dt = dt0;
    let mut alpha = spec.alpha0;
    let mut n_pos = 0u32;
    {
        let p = &mut sim.sys.particles;
        p.vx.iter_mut().for_each(|v| *v = 0.0);
        p.vy.iter_mut().for_each(|v| *v = 0.0);
    }
    sim.refresh_forces();
    let mut steps = 0;
    while steps < spec.max_steps {
        if worst_overlap(sim) <= spec.overlap_tolerance {
            break;
        }
        let p = &mut sim.sys.particles;
        let n = p.len();
        // Power and norms with the current forces.
        let (mut pw, mut vn, mut fnorm) = (0.0, 0.0, 0.0);
        for i in 0..n {
            pw += p.fx[i] * p.vx[i] + p.fy[i] * p.vy[i];
            vn += p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i];
            fnorm += p.fx[i] * p.fx[i] + p.fy[i] * p.fy[i];
        }
        if pw > 0.0 {
            let mix = if fnorm > 0.0 {
                alpha * (vn / fnorm).sqrt()
            } else {
                0.0
            };
            for i in 0..n {
                p.vx[i] = (1.0 - alpha) * p.vx[i] + mix * p.fx[i];
                p.vy[i] = (1.0 - alpha) * p.vy[i] + mix * p.fy[i];
            }
            n_pos += 1;
            if n_pos > spec.n_delay {
                dt = (dt * spec.f_inc).min(dt_max);
                alpha *= spec.f_alpha;
            }
        } else {
            n_pos = 0;
            dt *= spec.f_dec;
            alpha = spec.alpha0;
            p.vx.iter_mut().for_each(|v| *v = 0.0);
            p.vy.iter_mut().for_each(|v| *v = 0.0);
        }
        for i in 0..n {
            p.vx[i] += dt * p.fx[i] * p.inv_m[i];
            p.vy[i] += dt * p.fy[i] * p.inv_m[i];
            p.x[i] += dt * p.vx[i];
            p.y[i] += dt * p.vy[i];
        }
        sim.refresh_forces();
        steps += 1;
    }
    finish(sim, spec, steps)
}

/// Largest overlap of any kind: particle pairs, walls and the cruiser.
fn worst_overlap(sim: &Simulation) -> f64 {
    sim.stats.max_overlap.max(sim.stats.max_cruiser_overlap)
}
