//! Re-simulating the first ejection of a run for a movie: a run directory keeps
//! only its latest state, but the first ejection starts from the prepared
//! packing, which is kept, and every ejection is deterministic. The replay takes
//! exactly the steps of [`super::run`] (the same shift, simulation and
//! relaxation loop, its energy checks included, which decide the detector's
//! rebuilds), stopped early, and hands over snapshots on the way.

use super::{ejection, relax, simulation, ProtocolError};
use crate::engine::simulation::Simulation;
use crate::io::scenario::Scenario;
use crate::model::contact_laws;
use crate::model::system::System;

/// One snapshot of a replayed ejection.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Time since the shift.
    pub t: f64,
    /// The state.
    pub sys: System,
    /// Cruiser velocity along the heading.
    pub velocity: f64,
    /// Cruiser force along the heading.
    pub force: f64,
    /// Touching particle pairs (centres) and their elastic normal force (only
    /// if asked for).
    pub chains: Vec<([f64; 2], [f64; 2], f64)>,
}

/// The touching pairs of `sim` and their elastic normal force.
pub fn force_chains(sim: &Simulation) -> Vec<([f64; 2], [f64; 2], f64)> {
    let p = &sim.sys.particles;
    sim.candidates()
        .pairs
        .iter()
        .filter_map(|&[i, j]| {
            let (i, j) = (i as usize, j as usize);
            let o = contact_laws::pair(
                [p.x[i] - p.x[j], p.y[i] - p.y[j]],
                [0.0; 2],
                0.5 * (p.d[i] + p.d[j]),
                sim.model.eps,
                0.0,
            );
            (o.overlap > 0.0).then(|| ([p.x[i], p.y[i]], [p.x[j], p.y[j]], o.f[0].hypot(o.f[1])))
        })
        .collect()
}

/// Replay ejection 1 at `delta` from `prepared` (with its friction state, if
/// any) for `steps` steps, a snapshot every `every` steps from the shift on.
/// Returns the ids shifted and the snapshots.
pub fn first_ejection(
    sc: &Scenario,
    prepared: &System,
    friction: Option<&str>,
    delta: f64,
    steps: u64,
    every: u64,
    chains: bool,
) -> Result<(Vec<u64>, Vec<Snapshot>), ProtocolError> {
    let mut sys = prepared.clone();
    let ids = ejection::shift_pocketed(&mut sys, delta);
    let mut sim = simulation(sc, sys)?;
    if let Some(text) = friction {
        sim.restore_friction(text).map_err(ProtocolError::Io)?;
    }
    let t0 = sim.sys.time;
    let mut settings = super::relax_settings(sc);
    settings.max_steps = steps;
    settings.stride = every.max(1);
    let mut shots = Vec::new();
    let rep = relax::relax(&mut sim, &settings, &mut |s, _| {
        let c = s.sys.cruiser.as_ref().expect("a run has a cruiser");
        let h = c.heading;
        shots.push(Snapshot {
            t: s.sys.time - t0,
            velocity: c.vel[0] * h[0] + c.vel[1] * h[1],
            force: c.force[0] * h[0] + c.force[1] * h[1],
            chains: if chains { force_chains(s) } else { Vec::new() },
            sys: s.sys.clone(),
        });
    });
    rep.map_err(|cause| ProtocolError::BlowUp {
        stage: format!("replay of ejection 1 at delta {delta}"),
        cause,
    })?;
    Ok((ids, shots))
}
