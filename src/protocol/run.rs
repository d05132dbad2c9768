//! One run: a prepared configuration at one `delta`, ejected `N = 1..` times, each
//! ejection relaxed to convergence, with a summary row and a time series each.
//!
//! Files of a run (in its own directory), each written atomically, in this order:
//! `series_NNN.csv`, `state_NNN.csv` (the relaxed state, for resuming),
//! `ejection_NNN.csv` (the summary row, whose presence marks the ejection done).
//! A rerun resumes after the last complete ejection with identical results: after
//! a shift the simulation is rebuilt from the state either way.

use super::layout::{prepared_friction_path, run_dir};
use super::{ejection, relax, simulation, ProtocolError};
use crate::analysis::budget::{EnergyBudget, Terms, BUDGET_HEADER};
use crate::analysis::ensemble::{EjectionSummary, SUMMARY_HEADER};
use crate::analysis::phases::{self, Sample};
use crate::engine::forces::Energies;
use crate::engine::simulation::Simulation;
use crate::engine::simulation::Tally;
use crate::io::output::atomic_write;
use crate::io::scenario::Scenario;
use crate::io::state_file;
use crate::model::contact_laws;
use crate::model::system::System;
use std::fmt::Write as _;
use std::path::Path;

/// Column names of a time series (documented in the README).
pub const SERIES_HEADER: &str = "t,force_e,force_perp,contact_force_e,contact_force_perp,velocity_e,velocity_perp,displacement_e,kinetic,v_pair,v_wall,v_cruiser,v_notch,v_gravity,touching,ejected_touching";

/// Whether particle `i` touches the cruiser (body or notch, by MODEL.md's rule).
pub fn touches_cruiser(sys: &System, i: usize) -> bool {
    let Some(c) = &sys.cruiser else { return false };
    let p = &sys.particles;
    let pos = [p.x[i], p.y[i]];
    if c.in_channel(pos) {
        c.notch_segments().iter().any(|s| {
            let o = s.offset_to(pos);
            4.0 * (o[0] * o[0] + o[1] * o[1]) < p.d[i] * p.d[i]
        })
    } else {
        contact_laws::cruiser_body(
            [pos[0] - c.pos[0], pos[1] - c.pos[1]],
            p.d[i],
            c.radius,
            c.heading,
            1.0,
        )
        .overlap
            > 0.0
    }
}

/// One time-series row.
fn series_row(
    sim: &mut Simulation,
    t0: f64,
    x0: [f64; 2],
    ejected: &[usize],
    out: &mut String,
) -> Sample {
    let e = sim.energies();
    let sys = &sim.sys;
    let c = sys.cruiser.as_ref().expect("a run has a cruiser");
    let (h, t) = (c.heading, c.tangent());
    let along = |v: [f64; 2]| v[0] * h[0] + v[1] * h[1];
    let across = |v: [f64; 2]| v[0] * t[0] + v[1] * t[1];
    let gv = sim.model.gravity_vector();
    let grav = [c.mass * gv[0], c.mass * gv[1]];
    let contact = [c.force[0] - grav[0], c.force[1] - grav[1]];
    let disp = [c.pos[0] - x0[0], c.pos[1] - x0[1]];
    let touching = (0..sys.particles.len())
        .filter(|&i| touches_cruiser(sys, i))
        .count();
    let ej = ejected.iter().filter(|&&i| touches_cruiser(sys, i)).count();
    let _ = writeln!(
        out,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        sys.time - t0,
        along(c.force),
        across(c.force),
        along(contact),
        across(contact),
        along(c.vel),
        across(c.vel),
        along(disp),
        e.kinetic,
        e.pair,
        e.wall,
        e.cruiser,
        e.notch,
        e.gravity,
        touching,
        ej
    );
    Sample {
        t: sys.time - t0,
        velocity: along(c.vel),
        displacement: along(disp),
        ejected_touching: ej,
        force: along(c.force),
    }
}

/// Summaries already on disk for a run, in ejection order (stops at a gap).
pub fn completed(dir: &Path) -> Vec<EjectionSummary> {
    let mut v = Vec::new();
    for n in 1.. {
        let f = dir.join(format!("ejection_{n:03}.csv"));
        let Ok(text) = std::fs::read_to_string(&f) else {
            break;
        };
        match text.lines().nth(1).and_then(EjectionSummary::parse) {
            Some(s) => v.push(s),
            None => break,
        }
    }
    v
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> ProtocolError {
    ProtocolError::Io(format!("{}: {e}", path.display()))
}

/// Run (or resume) the ejections of one configuration at one `delta`, starting
/// from the `prepared` state. `progress(ejection, relax_step)` reports work.
pub fn run(
    sc: &Scenario,
    prepared: &System,
    configuration: u32,
    delta: f64,
    out: &Path,
    progress: &mut dyn FnMut(u32, u64),
) -> Result<Vec<EjectionSummary>, ProtocolError> {
    let dir = run_dir(out, configuration, delta);
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    let x0 = prepared
        .cruiser
        .as_ref()
        .ok_or_else(|| ProtocolError::Setup("the scene has no cruiser to eject with".into()))?
        .pos;
    let mut done = completed(&dir);
    // Resume after the latest ejection whose state is still on disk (only the
    // latest state is kept, so losing the last summary row leaves an earlier row
    // without its state); with none, start over from the prepared state. Every
    // ejection is deterministic from its starting state, so redone ejections
    // rewrite identical files.
    while done
        .last()
        .is_some_and(|s| !dir.join(format!("state_{:03}.csv", s.ejection)).exists())
    {
        done.pop();
    }
    let mut sys = match done.last() {
        None => prepared.clone(),
        Some(s) => {
            let f = dir.join(format!("state_{:03}.csv", s.ejection));
            state_file::read(&f).map_err(|e| ProtocolError::Io(e.to_string()))?
        }
    };
    // Spins and tangential histories of a frictional run, carried from one
    // ejection to the next through the same text that is saved for resuming.
    let friction_file = match done.last() {
        Some(s) => dir.join(format!("friction_{:03}.csv", s.ejection)),
        None => prepared_friction_path(out, configuration),
    };
    let mut friction: Option<String> = std::fs::read_to_string(friction_file).ok();
    let mut settings = super::relax_settings(sc);
    // Trajectory output (issue 9): observe often enough for both strides.
    settings.stride = crate::io::dump::EjectionTrajectory::observer_stride(
        sc.output.series_stride,
        sc.output.trajectory_stride,
    );
    let series_stride = sc.output.series_stride;
    let budget = sc.output.energy_budget;
    picture(&dir.join("before.svg"), prepared)?;
    let heading = sys
        .cruiser
        .as_ref()
        .map(|c| c.heading)
        .unwrap_or([1.0, 0.0]);
    let along = |p: [f64; 2]| (p[0] - x0[0]) * heading[0] + (p[1] - x0[1]) * heading[1];
    for n in (done.len() as u32 + 1)..=sc.protocol.ejections {
        let before = along(sys.cruiser.as_ref().map(|c| c.pos).unwrap_or(x0));
        // The energy before the shift, on a copy (the run's own simulation starts
        // after the shift, as it always did, so the trajectory is unchanged).
        let e_before = if budget {
            Some(state_energies(sc, &sys, friction.as_deref())?)
        } else {
            None
        };
        let ids = ejection::shift_pocketed_with(&mut sys, delta, sc.protocol.shift_landing);
        let ejected_idx: Vec<usize> = (0..sys.particles.len())
            .filter(|&i| ids.contains(&sys.particles.id[i]))
            .collect();
        let landed = ejection::landed_on_grains(&sys, &ejected_idx);
        let mut sim = simulation(sc, sys)?;
        if let Some(text) = &friction {
            sim.restore_friction(text).map_err(ProtocolError::Io)?;
        }
        let e_start = e_before.map(|_| sim.energies());
        if budget {
            sim.tally = Some(Tally::default());
        }
        let mut tallies: Vec<Tally> = Vec::new();
        let t0 = sim.sys.time;
        let mut series = String::with_capacity(1 << 16);
        series.push_str(SERIES_HEADER);
        series.push('\n');
        let mut samples = Vec::new();
        let mut traj = crate::io::dump::EjectionTrajectory::start(sc, &dir, n)
            .map_err(|e| ProtocolError::Io(e.to_string()))?;
        let rep = relax::relax(&mut sim, &settings, &mut |s, k| {
            if let Some(t) = &mut traj {
                t.observe(k, &s.sys, &ejected_idx);
            }
            if !k.is_multiple_of(series_stride) {
                return;
            }
            samples.push(series_row(s, t0, x0, &ejected_idx, &mut series));
            if let Some(t) = s.tally {
                tallies.push(t);
            }
            progress(n, k);
        });
        let rep = match rep {
            Ok(r) => r,
            Err(cause) => {
                // Keep the state at the stop for inspection (`cruiser forces FILE`).
                let bf = dir.join(format!("blowup_{n:03}.csv"));
                let _ = state_file::write(&sim.sys, &bf);
                return Err(ProtocolError::BlowUp {
                    stage: format!(
                        "configuration {configuration}, delta {delta}, ejection {n} (state at the stop: {})",
                        bf.display()
                    ),
                    cause,
                });
            }
        };
        let sim_friction = sim.friction_csv();
        let e_end = e_start.map(|_| sim.energies());
        let tally_end = sim.tally;
        let cruiser_mass = sim.sys.cruiser.as_ref().map_or(0.0, |c| c.mass);
        sys = sim.sys;
        let disp = along(sys.cruiser.as_ref().map(|c| c.pos).unwrap_or(x0));
        let ph = phases::detect(&samples, sc.output.phase_rule)
            .expect("the relaxation observes at least step 0");
        let summary = EjectionSummary {
            configuration,
            delta,
            ejection: n,
            ejected: ids.len(),
            displacement: disp,
            step_displacement: disp - before,
            relax_time: rep.time,
            relax_steps: rep.steps,
            converged: rep.converged,
            eta: rep.eta,
            peak_velocity: ph.peak_velocity,
            peak_time: ph.peak_time,
            phase_i_end: ph.end_i,
            phase_i_end_contact: ph.end_i_contact,
            phase_ii_end: ph.end_ii,
            gained: ph.gained,
        };
        if let Some(t) = traj {
            t.finish().map_err(|e| ProtocolError::Io(e.to_string()))?;
        }
        if let (Some(eb), Some(es), Some(ee), Some(te)) = (e_before, e_start, e_end, tally_end) {
            // The running sums at the end of phases I and II (the samples the phase
            // rule saw, at the series stride).
            let at = |time: f64| {
                samples
                    .iter()
                    .zip(&tallies)
                    .take_while(|(s, _)| s.t <= time)
                    .last()
                    .map_or(Tally::default(), |(_, t)| *t)
            };
            let b = EnergyBudget {
                configuration,
                delta,
                ejection: n,
                ejected: ids.len(),
                landed_on_grains: landed,
                shift: Terms::change(&eb, &es),
                kinetic_start: es.kinetic,
                kinetic_end: ee.kinetic,
                change: Terms::change(&es, &ee),
                dissipated: te,
                at_phase_i: at(ph.end_i),
                at_phase_ii: at(ph.end_ii),
                cruiser_peak_kinetic: 0.5 * cruiser_mass * ph.peak_velocity * ph.peak_velocity,
            };
            let bf = dir.join(format!("energy_{n:03}.csv"));
            atomic_write(
                &bf,
                format!("{BUDGET_HEADER}\n{}\n", b.csv_row()).as_bytes(),
            )
            .map_err(|e| io_err(&bf, e))?;
        }
        let sf = dir.join(format!("series_{n:03}.csv"));
        atomic_write(&sf, series.as_bytes()).map_err(|e| io_err(&sf, e))?;
        friction = sim_friction;
        if let Some(text) = &friction {
            let ff = dir.join(format!("friction_{n:03}.csv"));
            atomic_write(&ff, text.as_bytes()).map_err(|e| io_err(&ff, e))?;
        }
        let st = dir.join(format!("state_{n:03}.csv"));
        state_file::write(&sys, &st).map_err(|e| ProtocolError::Io(e.to_string()))?;
        let ef = dir.join(format!("ejection_{n:03}.csv"));
        atomic_write(
            &ef,
            format!("{SUMMARY_HEADER}\n{}\n", summary.csv_row()).as_bytes(),
        )
        .map_err(|e| io_err(&ef, e))?;
        // Only the latest state is needed to resume.
        if n > 1 {
            let _ = std::fs::remove_file(dir.join(format!("state_{:03}.csv", n - 1)));
            let _ = std::fs::remove_file(dir.join(format!("friction_{:03}.csv", n - 1)));
        }
        done.push(summary);
    }
    picture(&dir.join("after.svg"), &sys)?;
    Ok(done)
}

/// The energy terms of a state under the scene's model (kinetic included), on a
/// simulation of its own, so the caller's trajectory is untouched; with the
/// friction state of a frictional run, its tangential springs too.
fn state_energies(
    sc: &Scenario,
    sys: &System,
    friction: Option<&str>,
) -> Result<Energies, ProtocolError> {
    let mut sim = simulation(sc, sys.clone())?;
    if let Some(text) = friction {
        sim.restore_friction(text).map_err(ProtocolError::Io)?;
    }
    Ok(sim.energies())
}

/// The energy budgets on disk for a run, in ejection order (stops at a gap).
pub fn budgets(dir: &Path) -> Vec<EnergyBudget> {
    let mut out = Vec::new();
    for n in 1.. {
        let Ok(text) = std::fs::read_to_string(dir.join(format!("energy_{n:03}.csv"))) else {
            break;
        };
        match text.lines().nth(1).and_then(EnergyBudget::parse) {
            Some(b) => out.push(b),
            None => break,
        }
    }
    out
}

/// A picture of a state (`before.svg` / `after.svg` of a run).
fn picture(path: &Path, sys: &System) -> Result<(), ProtocolError> {
    crate::io::render::render_to_file(sys, path, &crate::io::render::RenderOptions::default())
        .map_err(|e| ProtocolError::Io(e.to_string()))
}
