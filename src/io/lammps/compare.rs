//! The cross-check: LAMMPS's trajectory of an exported state against our
//! integrator's, frame by frame, and the force agreement at a state.

use std::fmt::Write as _;

use super::error::LammpsError;
use super::export::{has_notch, DumpSchedule};
use super::run::{run_state, Frame, LammpsRun};
use crate::engine::candidates::Candidates;
use crate::engine::detection::brute_force::BruteForce;
use crate::engine::detection::detector::Detector;
use crate::engine::detection::native::VerletList;
use crate::engine::forces::{accumulate, Breakdown, Energies, LawContext};
use crate::engine::simulation::Simulation;
use crate::model::friction::{ContactCounts, Convention};
use crate::model::params::ModelParams;
use crate::model::system::System;

/// Whether the notch could act on some particle of `sys`: a centre in the notch
/// channel and within reach of the body. While this is false, our notched cruiser
/// and LAMMPS's plain disc exert identical forces.
pub fn notch_would_matter(sys: &System) -> bool {
    let Some(c) = &sys.cruiser else {
        return false;
    };
    if !has_notch(c) {
        return false;
    }
    let p = &sys.particles;
    (0..p.len()).any(|i| {
        let pos = [p.x[i], p.y[i]];
        let (dx, dy) = (pos[0] - c.pos[0], pos[1] - c.pos[1]);
        let reach = c.radius + 0.5 * p.d[i];
        dx * dx + dy * dy < reach * reach && c.in_channel(pos)
    })
}

/// Every force term of our model at the state `sys` (all-pairs detection).
pub fn our_breakdown(sys: &System, model: &ModelParams) -> Breakdown {
    let mut cand = Candidates::default();
    BruteForce::default().update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &LawContext::new(model), &mut b);
    b.energies.kinetic = sys.kinetic_energy();
    b
}

/// Our energy terms at the state `sys` (kinetic from its velocities).
pub fn our_energies(sys: &System, model: &ModelParams) -> Energies {
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &LawContext::new(model), &mut b);
    let mut e = b.energies;
    e.kinetic = sys.kinetic_energy();
    e
}

/// Force agreement at one frame: ours from the frame's state against LAMMPS's dump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceAgreement {
    /// Largest `|F_lammps - F_ours|` over particles (and the cruiser).
    pub max_abs: f64,
    /// `max_abs` over the largest `|F_ours|`.
    pub rel_to_max: f64,
    /// Largest `|F_lammps - F_ours| / |F_ours|` over particles whose force is above
    /// `1e-6` of the largest.
    pub max_rel: f64,
    /// Largest `|F_ours|`.
    pub max_force: f64,
    /// Difference of the total force on the cruiser, if any.
    pub cruiser_abs: f64,
    /// Largest particle torque difference (frictional comparisons; 0 otherwise).
    pub torque_abs: f64,
    /// Largest `|torque_ours|`.
    pub max_torque: f64,
}

/// Compare LAMMPS's forces in `frame` with ours evaluated at the same positions
/// (frictionless forces: a frictional force needs the contact histories, see
/// [`compare_state`] for step 0).
pub fn force_agreement(
    run: &LammpsRun,
    base: &System,
    model: &ModelParams,
    frame: &Frame,
) -> ForceAgreement {
    let s = run.state_at(base, frame);
    let b = our_breakdown(&s, model);
    let order = s.particles.order_by_id();
    agreement(
        &order,
        &|i| b.total(i),
        None,
        s.cruiser.as_ref().map(|_| b.cruiser_force),
        frame,
    )
}

/// Force (and torque) agreement of our per-particle values with `frame`.
fn agreement(
    order: &[usize],
    force: &dyn Fn(usize) -> [f64; 2],
    torque: Option<&[f64]>,
    cruiser: Option<[f64; 2]>,
    frame: &Frame,
) -> ForceAgreement {
    let mut max_force: f64 = 0.0;
    let (mut torque_abs, mut max_torque): (f64, f64) = (0.0, 0.0);
    let mut diffs = Vec::with_capacity(order.len());
    for (k, &i) in order.iter().enumerate() {
        let f = force(i);
        let m = f[0].hypot(f[1]);
        let d = (frame.fx[k] - f[0]).hypot(frame.fy[k] - f[1]);
        max_force = max_force.max(m);
        diffs.push((d, m));
        if let Some(t) = torque {
            torque_abs = torque_abs.max((frame.torque[k] - t[i]).abs());
            max_torque = max_torque.max(t[i].abs());
        }
    }
    let mut cruiser_abs = 0.0;
    if let Some(f) = cruiser {
        let n = order.len();
        max_force = max_force.max(f[0].hypot(f[1]));
        cruiser_abs = (frame.fx[n] - f[0]).hypot(frame.fy[n] - f[1]);
    }
    let max_abs = diffs.iter().map(|x| x.0).fold(cruiser_abs, f64::max);
    let max_rel = diffs
        .iter()
        .filter(|x| x.1 > 1e-6 * max_force)
        .map(|x| x.0 / x.1)
        .fold(0.0, f64::max);
    ForceAgreement {
        max_abs,
        rel_to_max: max_abs / max_force,
        max_rel,
        max_force,
        cruiser_abs,
        torque_abs,
        max_torque,
    }
}

/// One sampled step of a comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareRow {
    /// Step number.
    pub step: u64,
    /// Simulated time.
    pub time: f64,
    /// Largest particle position difference `|x_ours - x_lammps|`.
    pub max_dx: f64,
    /// Largest particle velocity difference.
    pub max_dv: f64,
    /// Largest particle angular velocity difference (0 when frictionless).
    pub max_dw: f64,
    /// Cruiser position difference (0 without a cruiser).
    pub cruiser_dx: f64,
    /// Our cruiser's angular velocity (0 unless it rotates).
    pub cruiser_omega: f64,
    /// Cruiser angular velocity difference.
    pub cruiser_dw: f64,
    /// Our energy terms.
    pub ours: Energies,
    /// Energy terms of the LAMMPS state (evaluated with our laws). In a frictional
    /// comparison the kinetic energy includes the dumped spins' (`I = m d^2 / 8`),
    /// but the tangential spring energy is missing (LAMMPS's contact histories are
    /// not dumped), while ours includes it.
    pub lammps: Energies,
    /// Whether the notch could act on some particle in our state at this step.
    pub notch_active: bool,
}

/// Our run against LAMMPS from one initial state.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Sampled steps.
    pub rows: Vec<CompareRow>,
    /// Forces at step 0.
    pub initial_forces: ForceAgreement,
    /// The cruiser's notch was dropped for LAMMPS.
    pub notch_dropped: bool,
    /// Time step.
    pub dt: f64,
    /// Our contact counts summed over every step (contact-steps; frictional
    /// models only): how many touching contacts stuck and slid.
    pub contact_steps: ContactCounts,
    /// Steps in which at least one contact slid (frictional models only).
    pub steps_with_sliding: u64,
    /// Our model is frictional in our own convention, which LAMMPS cannot
    /// express (see [`Export::convention_differs`]): agreement is not expected.
    pub convention_differs: bool,
}

/// Run our [`Simulation`] (native [`VerletList`] detector, skin 0.3) and LAMMPS
/// from the same `sys` for `steps` steps, sampling on `schedule`.
pub fn compare(
    sys: &System,
    model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Comparison, LammpsError> {
    compare_with(sys, model, model, steps, schedule)
}

/// As [`compare`], but LAMMPS runs `lammps_model` while we run `model`: measures
/// how large a trajectory difference a given model discrepancy makes (the
/// sensitivity that justifies a tolerance). Energies of both are evaluated with
/// `model`.
pub fn compare_with(
    sys: &System,
    model: &ModelParams,
    lammps_model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Comparison, LammpsError> {
    compare_state(sys, None, model, lammps_model, steps, schedule)
}

/// As [`compare_with`], from a state whose particles spin at `omega` (by storage
/// index; needs a frictional `model`, else the spins are ignored by us).
pub fn compare_state(
    sys: &System,
    omega: Option<&[f64]>,
    model: &ModelParams,
    lammps_model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Comparison, LammpsError> {
    let lr = run_state(sys, omega, lammps_model, steps, schedule)?;
    let mut sim = Simulation::new(sys.clone(), model.clone(), Box::new(VerletList::new(0.3)));
    if let (Some(w), Some(f)) = (omega, &mut sim.friction) {
        f.omega.copy_from_slice(w);
        sim.refresh_forces();
    }
    let order = sys.particles.order_by_id();
    // Step 0: frictionless, our force breakdown at LAMMPS's positions; frictional,
    // the simulation's own first forces and torques (every history is zero in both).
    let initial_forces = match &sim.friction {
        None => force_agreement(&lr, sys, model, &lr.frames[0]),
        Some(fs) => {
            let p = &sim.sys.particles;
            agreement(
                &order,
                &|i| [p.fx[i], p.fy[i]],
                Some(&fs.torque),
                sim.sys.cruiser.as_ref().map(|c| c.force),
                &lr.frames[0],
            )
        }
    };
    let mut rows = Vec::with_capacity(lr.frames.len());
    let mut contact_steps = ContactCounts::default();
    let mut steps_with_sliding = 0;
    for f in &lr.frames {
        if sim.friction.is_some() {
            while sim.steps < f.step {
                sim.run(1)?;
                let c = sim.friction.as_ref().map(|s| s.counts).unwrap_or_default();
                let mut slid = false;
                for (sum, one) in [
                    (&mut contact_steps.pair, c.pair),
                    (&mut contact_steps.wall, c.wall),
                    (&mut contact_steps.cruiser, c.cruiser),
                    (&mut contact_steps.notch, c.notch),
                ] {
                    sum.touching += one.touching;
                    sum.sliding += one.sliding;
                    slid |= one.sliding > 0;
                }
                steps_with_sliding += u64::from(slid);
            }
        } else {
            sim.run(f.step - sim.steps)?;
        }
        let s = &sim.sys;
        let p = &s.particles;
        let (mut max_dx, mut max_dv, mut max_dw): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let spin = sim.friction.as_ref().map(|s| &s.omega);
        for (k, &i) in order.iter().enumerate() {
            max_dx = max_dx.max((p.x[i] - f.x[k]).hypot(p.y[i] - f.y[k]));
            max_dv = max_dv.max((p.vx[i] - f.vx[k]).hypot(p.vy[i] - f.vy[k]));
            max_dw = max_dw.max((spin.map_or(0.0, |w| w[i]) - f.omega[k]).abs());
        }
        let n = order.len();
        let cruiser_dx = s
            .cruiser
            .as_ref()
            .map_or(0.0, |c| (c.pos[0] - f.x[n]).hypot(c.pos[1] - f.y[n]));
        let cruiser_omega = sim.friction.as_ref().map_or(0.0, |s| s.cruiser_omega);
        let cruiser_dw = if s.cruiser.is_some() {
            (cruiser_omega - f.omega[n]).abs()
        } else {
            0.0
        };
        let notch_active = notch_would_matter(s);
        let ours = sim.energies();
        let mut lammps = our_energies(&lr.state_at(sys, f), model);
        if sim.friction.is_some() {
            lammps.kinetic += order
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    let q = &sys.particles;
                    q.m[i] * q.d[i] * q.d[i] / 16.0 * f.omega[k] * f.omega[k]
                })
                .sum::<f64>();
        }
        rows.push(CompareRow {
            step: f.step,
            time: f.step as f64 * model.dt,
            max_dx,
            max_dv,
            max_dw,
            cruiser_dx,
            cruiser_omega,
            cruiser_dw,
            ours,
            lammps,
            notch_active,
        });
    }
    Ok(Comparison {
        rows,
        initial_forces,
        notch_dropped: lr.export.notch_dropped,
        dt: model.dt,
        contact_steps,
        steps_with_sliding,
        convention_differs: model.friction.is_on()
            && model.friction.convention == Convention::Contact,
    })
}

impl Comparison {
    /// Exponential growth rate `lambda` (per unit time) of the position difference,
    /// `max_dx ~ exp(lambda t)`: least-squares slope of `ln max_dx` against time
    /// over the rows with `lo <= max_dx <= hi` (the chaotic, still-linearised
    /// regime). `None` with fewer than three such rows.
    pub fn growth_rate(&self, lo: f64, hi: f64) -> Option<f64> {
        let pts: Vec<(f64, f64)> = self
            .rows
            .iter()
            .filter(|r| r.step > 0 && r.max_dx >= lo && r.max_dx <= hi)
            .map(|r| (r.time, r.max_dx.ln()))
            .collect();
        if pts.len() < 3 {
            return None;
        }
        let n = pts.len() as f64;
        let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let ml = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mt) * (p.0 - mt)).sum();
        (sxx > 0.0).then(|| sxy / sxx)
    }

    /// Largest position difference over the rows up to and including `step`.
    pub fn max_dx_until(&self, step: u64) -> f64 {
        self.rows
            .iter()
            .filter(|r| r.step <= step)
            .map(|r| r.max_dx)
            .fold(0.0, f64::max)
    }

    /// The rows as CSV (one line per sampled step).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "step,time,max_dx,max_dv,cruiser_dx,ke_ours,pe_ours,ke_lammps,pe_lammps,notch_active\n",
        );
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{},{},{:e},{:e},{:e},{:.17e},{:.17e},{:.17e},{:.17e},{}",
                r.step,
                r.time,
                r.max_dx,
                r.max_dv,
                r.cruiser_dx,
                r.ours.kinetic,
                r.ours.potential(),
                r.lammps.kinetic,
                r.lammps.potential(),
                r.notch_active
            );
        }
        s
    }
}
