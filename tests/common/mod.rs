//! Shared helpers for the physics validation tests: build systems of given discs,
//! models with chosen damping / gravity / time step, and small comparison helpers.
//!
//! Every integration test file includes this module with `mod common;` and uses a
//! different subset of it, hence the `dead_code` allowance.
#![allow(dead_code)]

use cruiser::engine::detection::native::VerletList;
use cruiser::engine::simulation::Simulation;
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::params::ModelParams;
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::units::disc_mass;
use cruiser::model::walls::SimBox;

/// One disc to put into a system: diameter, position, velocity.
#[derive(Debug, Clone, Copy)]
pub struct Disc {
    pub d: f64,
    pub pos: [f64; 2],
    pub vel: [f64; 2],
}

impl Disc {
    pub fn new(d: f64, pos: [f64; 2], vel: [f64; 2]) -> Self {
        Self { d, pos, vel }
    }
}

/// A system in a square box of side `side` holding `discs` (mass `d^2`, ids in order)
/// and optionally a cruiser.
pub fn system(side: f64, discs: &[Disc], cruiser: Option<Cruiser>) -> System {
    let mut particles = Particles::default();
    for (k, disc) in discs.iter().enumerate() {
        particles.push(k as u64, disc.d, disc_mass(disc.d), disc.pos, disc.vel);
    }
    System {
        sim_box: SimBox::new(side),
        particles,
        cruiser,
        time: 0.0,
    }
}

/// The paper's cruiser (R = 7.56, 2 x 2 notch) at `pos` with heading `e`.
pub fn paper_cruiser(pos: [f64; 2], heading: [f64; 2]) -> Cruiser {
    Cruiser::new(pos, 7.56, heading, Notch::default())
}

/// Default model with the given damping `b`, gravity `g` and time step `dt`.
pub fn model(damping: f64, gravity: f64, dt: f64) -> ModelParams {
    let m = ModelParams {
        damping,
        gravity,
        dt,
        ..ModelParams::default()
    };
    m.validate("model.").expect("test model must be valid");
    m
}

/// A simulation with the native Verlet-list backend (skin 0.3).
pub fn simulation(sys: System, model: ModelParams) -> Simulation {
    Simulation::new(sys, model, Box::new(VerletList::new(0.3)))
}

/// Relative error `|a - b| / |b|`.
pub fn rel_err(measured: f64, expected: f64) -> f64 {
    (measured - expected).abs() / expected.abs()
}

/// Observed convergence order from errors at `dt` and `dt/2`: `log2(e1 / e2)`.
pub fn order(err_dt: f64, err_half: f64) -> f64 {
    (err_dt / err_half).log2()
}

/// Effective mass `m_i m_j / (m_i + m_j)` of two discs of diameters `di`, `dj`.
pub fn m_eff(di: f64, dj: f64) -> f64 {
    let (mi, mj) = (disc_mass(di), disc_mass(dj));
    mi * mj / (mi + mj)
}

/// Bit patterns of every position and velocity (particles, then the cruiser).
pub fn state_bits(sys: &System) -> Vec<u64> {
    let p = &sys.particles;
    let mut v: Vec<u64> =
        p.x.iter()
            .chain(&p.y)
            .chain(&p.vx)
            .chain(&p.vy)
            .map(|f| f.to_bits())
            .collect();
    if let Some(c) = &sys.cruiser {
        v.extend(c.pos.iter().chain(&c.vel).map(|f| f.to_bits()));
    }
    v
}
