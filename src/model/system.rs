//! The simulated system: box, particles, optional cruiser and the clock.

use crate::cruiser::Cruiser;
use crate::particles::Particles;
use crate::walls::SimBox;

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
