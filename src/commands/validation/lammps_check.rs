//! Section 1: the LAMMPS cross-check, through [`crate::io::lammps`].
//!
//! Quick: a 324-disc lattice under gravity and a 600-disc packing with a cruiser
//! body, 2000 steps each: forces at step 0 and trajectories to round-off. Full: in
//! addition a 900-disc settling run of 4x10^4 steps (t = 400): the position
//! difference against the step count with its exponential growth rate, and the
//! energies of both codes over the run. If `lmp` is missing every check fails.

use super::check::{Check, SectionResult, Settings};
use super::plot::{chart, Series};
use crate::io::lammps::{self, Comparison, DumpSchedule};
use crate::model::cruiser::{Cruiser, Notch};
use crate::model::params::ModelParams;
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::units::{disc_mass, D_LARGE, D_SMALL};
use crate::model::walls::SimBox;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;

/// Bidisperse discs on a jittered `nx x nx` lattice of pitch `a` (box side `nx a`),
/// velocities uniform in `[-v, v]` (the case of `tests/lammps_crosscheck.rs`).
pub fn lattice(nx: usize, a: f64, jitter: f64, v: f64, seed: u64) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = nx as f64 * a;
    let mut p = Particles::default();
    for iy in 0..nx {
        for ix in 0..nx {
            let d = if rng.random::<bool>() {
                D_SMALL
            } else {
                D_LARGE
            };
            let x = -0.5 * side + (ix as f64 + 0.5) * a + jitter * rng.random_range(-1.0..1.0);
            let y = -0.5 * side + (iy as f64 + 0.5) * a + jitter * rng.random_range(-1.0..1.0);
            let vel = [
                v * rng.random_range(-1.0..1.0),
                v * rng.random_range(-1.0..1.0),
            ];
            p.push((iy * nx + ix) as u64, d, disc_mass(d), [x, y], vel);
        }
    }
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: None,
        time: 0.0,
    }
}

/// A cruiser of radius `r` at the origin heading +x pressed into `sys`, with an
/// empty sector in front of the notch so that no disc reaches it in a short run.
pub fn with_cruiser(mut sys: System, r: f64) -> System {
    let c = Cruiser::new([0.0, 0.0], r, [1.0, 0.0], Notch::default());
    let (xs, ys) = (sys.particles.x.clone(), sys.particles.y.clone());
    sys.particles.retain(|i| {
        let (x, y) = (xs[i], ys[i]);
        let (u, w) = c.frame([x, y]);
        let in_hole = u > 0.0 && w.abs() < 3.0 && x.hypot(y) < r + 4.0;
        x.hypot(y) >= r + 0.3 && !in_hole
    });
    sys.cruiser = Some(c);
    sys
}

const NAMES_QUICK: [&str; 6] = [
    "lammps.initial_force_rel",
    "lammps.max_dx_100",
    "lammps.max_dx_2000",
    "lammps.energy_rel_2000",
    "lammps.cruiser_dx_2000",
    "lammps.cruiser_notch_inactive",
];
const NAMES_FULL: [&str; 4] = [
    "lammps.long.max_dx_5000",
    "lammps.long.growth_rate",
    "lammps.long.energy_rel_roundoff",
    "lammps.long.potential_rel_end",
];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Run section 1.
pub fn run(s: &Settings) -> SectionResult {
    let mut r = SectionResult::default();
    let lmp = match lammps::find_lmp() {
        Ok(p) => p,
        Err(e) => {
            let names: Vec<&str> = if s.quick {
                NAMES_QUICK.to_vec()
            } else {
                NAMES_QUICK.iter().chain(&NAMES_FULL).copied().collect()
            };
            for n in names {
                r.checks.push(Check::failed(1, n, &e.to_string()));
            }
            r.markdown = format!("**The LAMMPS cross-check could not run: {e}.** Every check of this section fails.\n");
            return r;
        }
    };
    let model = ModelParams::default();
    let md = &mut r.markdown;
    let _ = writeln!(
        md,
        "LAMMPS binary `{}`; the export (pair `granular hooke`, `wall/gran`, the cruiser as a plain disc) \
         is described in `src/io/lammps/` and `validation/lammps/README.md`. Our side: native Verlet list, \
         skin 0.3, the default model (b = 0.5, g = 1e-3, dt = 0.01).\n",
        lmp.display()
    );

    // (a) Small lattice: forces and trajectory to round-off.
    s.log("LAMMPS: 324-disc lattice, 2000 steps");
    let sys = lattice(18, 1.2, 0.05, 0.05, 1);
    match lammps::compare(&sys, &model, 2000, DumpSchedule::Log) {
        Ok(c) => {
            let last = c.rows.last().expect("rows");
            let erel = rel(last.ours.total(), last.lammps.total());
            r.checks.push(Check::at_most(
                1,
                NAMES_QUICK[0],
                c.initial_forces.rel_to_max,
                1e-13,
                "324 discs: max |F_lammps - F_ours| / max |F| at step 0 (round-off is ~1e-16)",
            ));
            r.checks.push(Check::at_most(
                1,
                NAMES_QUICK[1],
                c.max_dx_until(100),
                1e-12,
                "largest particle position difference up to step 100 (d_s): round-off only",
            ));
            r.checks.push(Check::at_most(
                1,
                NAMES_QUICK[2],
                c.max_dx_until(2000),
                1e-9,
                "up to step 2000: round-off grown by chaos (a 1 ppm damping error gives > 1e-7)",
            ));
            r.checks.push(Check::at_most(
                1,
                NAMES_QUICK[3],
                erel,
                1e-9,
                "relative difference of the total energy at step 2000",
            ));
            let _ = writeln!(
                md,
                "Small case (18 x 18 jittered lattice, 324 discs, 2000 steps, log-spaced dumps):\n"
            );
            let _ = writeln!(md, "| step | max dx | max dv | KE ours | KE LAMMPS | PE ours | PE LAMMPS |\n|---|---|---|---|---|---|---|");
            for row in c
                .rows
                .iter()
                .filter(|x| [1, 10, 100, 500, 1000, 2000].contains(&x.step))
            {
                let _ = writeln!(
                    md,
                    "| {} | {:.2e} | {:.2e} | {:.12e} | {:.12e} | {:.12e} | {:.12e} |",
                    row.step,
                    row.max_dx,
                    row.max_dv,
                    row.ours.kinetic,
                    row.lammps.kinetic,
                    row.ours.potential(),
                    row.lammps.potential()
                );
            }
            let _ = writeln!(md, "\nInitial forces: max abs diff {:.2e}, relative to the largest force {:.2e}, largest per-disc relative {:.2e}.\n",
                c.initial_forces.max_abs, c.initial_forces.rel_to_max, c.initial_forces.max_rel);
        }
        Err(e) => {
            for n in &NAMES_QUICK[..4] {
                r.checks.push(Check::failed(1, n, &e.to_string()));
            }
        }
    }

    // (b) Cruiser body pressed into a packing.
    s.log("LAMMPS: cruiser body, 2000 steps");
    let sys = with_cruiser(lattice(26, 1.2, 0.05, 0.05, 2), 4.0);
    match lammps::compare(&sys, &model, 2000, DumpSchedule::Log) {
        Ok(c) => {
            let cdx = c.rows.iter().map(|x| x.cruiser_dx).fold(0.0, f64::max);
            let inactive = c
                .rows
                .iter()
                .all(|x| !x.notch_active && x.ours.notch == 0.0);
            r.checks.push(Check::at_most(1, NAMES_QUICK[4], cdx.max(c.max_dx_until(2000)), 1e-9,
                "cruiser R = 4 pressed into 600 discs: largest cruiser or particle position difference up to step 2000"));
            r.checks.push(Check::holds(1, NAMES_QUICK[5], inactive,
                "no disc reached the notch (which LAMMPS does not model), so the comparison is valid"));
            let _ = writeln!(md, "Cruiser case ({} discs, cruiser R = 4 exported as a plain disc): cruiser max |dx| = {cdx:.2e}, particles {:.2e} over 2000 steps; notch never active: {inactive}.\n",
                sys.particles.len(), c.max_dx_until(2000));
        }
        Err(e) => {
            for n in &NAMES_QUICK[4..] {
                r.checks.push(Check::failed(1, n, &e.to_string()));
            }
        }
    }
    if s.quick {
        return r;
    }

    // (c) Long settling run: divergence and energies.
    let steps = 40_000;
    s.log("LAMMPS: 900-disc settling run, 4e4 steps");
    let sys = lattice(30, 1.2, 0.05, 0.05, 3);
    match lammps::compare(&sys, &model, steps, DumpSchedule::Every(500)) {
        Ok(c) => long_run(&mut r, s, &c, steps),
        Err(e) => {
            for n in NAMES_FULL {
                r.checks.push(Check::failed(1, n, &e.to_string()));
            }
        }
    }
    r
}

fn long_run(r: &mut SectionResult, s: &Settings, c: &Comparison, steps: u64) {
    let csv = s.out_dir.join("lammps_divergence.csv");
    let _ = crate::io::output::atomic_write(&csv, c.to_csv().as_bytes());
    let lambda = c.growth_rate(1e-14, 1e-4).unwrap_or(f64::NAN);
    // Energies while the trajectories still agree to round-off (dx < 1e-9).
    let erel = c
        .rows
        .iter()
        .filter(|x| x.max_dx < 1e-9)
        .map(|x| rel(x.ours.total(), x.lammps.total()))
        .fold(0.0, f64::max);
    let last = c.rows.last().expect("rows");
    let pend = rel(last.ours.potential(), last.lammps.potential());
    r.checks.push(Check::at_most(
        1,
        NAMES_FULL[0],
        c.max_dx_until(5000),
        1e-10,
        "900 discs settling under gravity: largest position difference up to step 5000 (t = 50)",
    ));
    r.checks.push(Check::at_most(1, NAMES_FULL[1], lambda, 0.2,
        "growth rate of ln max dx per time unit over 1e-14..1e-4 (chaos, not a model error: a model error shows as a jump at step 1)"));
    r.checks.push(Check::at_most(
        1,
        NAMES_FULL[2],
        erel,
        1e-9,
        "largest relative total-energy difference while max dx < 1e-9",
    ));
    r.checks.push(Check::at_most(1, NAMES_FULL[3], pend, 1e-2,
        "relative potential-energy difference at the end (t = 400): different microstates, same settled state"));
    let md = &mut r.markdown;
    let _ = writeln!(md, "Long case: 30 x 30 lattice (900 discs, box 36), gravity on, damped (it settles), {steps} steps, dumps every 500 (`lammps_divergence.csv`):\n");
    let _ = writeln!(md, "| step | t | max dx | KE ours | KE LAMMPS | PE ours | PE LAMMPS |\n|---|---|---|---|---|---|---|");
    for row in c
        .rows
        .iter()
        .filter(|x| x.step % 5000 == 0 || x.step == 500 || x.step == 1000)
    {
        let _ = writeln!(
            md,
            "| {} | {} | {:.2e} | {:.6e} | {:.6e} | {:.8e} | {:.8e} |",
            row.step,
            row.time,
            row.max_dx,
            row.ours.kinetic,
            row.lammps.kinetic,
            row.ours.potential(),
            row.lammps.potential()
        );
    }
    let _ = writeln!(md, "\nGrowth rate of the difference: lambda = {lambda:.4} per time unit (e-folding time {:.1}); \
        the paper-size run of `validation/lammps/README.md` measured 0.052 (19 time units). \
        Energies agree to {erel:.1e} while the trajectories agree; at the end the potential energies differ by {pend:.1e}.\n", 1.0 / lambda);
    let pts = |f: &dyn Fn(&crate::io::lammps::CompareRow) -> f64| -> Vec<(f64, f64)> {
        c.rows
            .iter()
            .filter(|x| x.step > 0)
            .map(|x| (x.time, f(x)))
            .collect()
    };
    let svg = s.out_dir.join("lammps_divergence.svg");
    let _ = chart(
        &svg,
        "ours vs LAMMPS: 900 discs settling under gravity",
        "time",
        "difference",
        &[
            Series::line("max |x_ours - x_lammps|", pts(&|x| x.max_dx)),
            Series::line("max |v_ours - v_lammps|", pts(&|x| x.max_dv)),
            Series::line(
                "|E_ours - E_lammps| / |E|",
                pts(&|x| rel(x.ours.total(), x.lammps.total())),
            ),
        ],
        false,
        true,
    );
    let _ = writeln!(md, "![divergence](lammps_divergence.svg)\n");
}
