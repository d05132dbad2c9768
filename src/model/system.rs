//! The simulated system: box, particles, optional cruiser and the clock.

use crate::model::cruiser::Cruiser;
use crate::model::particles::Particles;
use crate::model::walls::SimBox;

/// Everything that defines a state (and what a state file holds).
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    /// The square container.
    pub sim_box: SimBox,
    /// The granular particles.
    pub particles: Particles,
    /// The cruiser, if the scene has one.
    pub cruiser: Option<Cruiser>,
    /// Simulated time.
    pub time: f64,
}

impl System {
    /// Total kinetic energy of particles and cruiser.
    pub fn kinetic_energy(&self) -> f64 {
        let mut k = self.particles.kinetic_energy();
        if let Some(c) = &self.cruiser {
            k += 0.5 * c.mass * (c.vel[0] * c.vel[0] + c.vel[1] * c.vel[1]);
        }
        k
    }

    /// Total linear momentum of particles and cruiser.
    pub fn momentum(&self) -> [f64; 2] {
        let p = &self.particles;
        let mut m = [0.0; 2];
        for i in 0..p.len() {
            m[0] += p.m[i] * p.vx[i];
            m[1] += p.m[i] * p.vy[i];
        }
        if let Some(c) = &self.cruiser {
            m[0] += c.mass * c.vel[0];
            m[1] += c.mass * c.vel[1];
        }
        m
    }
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
