//! Protocol step 3: overlap removal by FIRE minimisation of the elastic energy
//! (Bitzek et al., PRL 97, 170201 (2006)), at g = 0, damping off, cruiser held.
//!
//! Each FIRE step: semi-implicit Euler `v += F/m dt; x += v dt` with the FIRE mix
//! `v <- (1 - alpha) v + alpha |v| F/|F|` while the power `P = F.v` is positive;
//! on `P <= 0` the velocities are zeroed, `dt` shrinks and `alpha` resets.

use crate::engine::simulation::Simulation;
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
pub fn minimise(sim: &mut Simulation, spec: &FireSpec) -> FireReport {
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

/// Largest overlap of any kind: particle pairs, walls and the cruiser.
fn worst_overlap(sim: &Simulation) -> f64 {
    sim.stats.max_overlap.max(sim.stats.max_cruiser_overlap)
}
