//! Section 4: backend agreement and the analytic tests, recomputed here (small
//! versions of `tests/rapier_agreement.rs`, `restitution.rs`, `energy.rs`,
//! `walls.rs`; the library cannot call test code).

use super::check::{fmt_num, Check, SectionResult, Settings};
use crate::engine::candidates::Candidates;
use crate::engine::detection::brute_force::BruteForce;
use crate::engine::detection::detector::Detector;
use crate::engine::detection::native::VerletList;
use crate::engine::detection::rapier::{RapierDetector, RapierMode};
use crate::engine::forces::{accumulate, Breakdown, LawContext};
use crate::engine::simulation::Simulation;
use crate::model::cruiser::{Cruiser, Notch};
use crate::model::params::{ContactTimescale, ModelParams};
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::units::disc_mass;
use crate::model::walls::SimBox;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;

/// `n` random discs at packing fraction `phi` (overlaps allowed), velocities up to
/// `v`, a cruiser of radius `r` at a random spot with a random heading.
pub fn random_system(seed: u64, n: usize, phi: f64, v: f64, r: f64, carve: bool) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ds: Vec<f64> = (0..n)
        .map(|_| if rng.random::<bool>() { 1.0 } else { 1.4 })
        .collect();
    let side = SimBox::side_for_packing_fraction(ds.iter().map(|d| d * d).sum(), phi);
    let half = 0.5 * side;
    let mut p = Particles::default();
    for (k, &d) in ds.iter().enumerate() {
        let pos = [rng.random_range(-half..half), rng.random_range(-half..half)];
        let vel = [rng.random_range(-v..=v), rng.random_range(-v..=v)];
        p.push(k as u64, d, d * d, pos, vel);
    }
    let m = r + 1.5;
    let pos = [
        rng.random_range(-half + m..half - m),
        rng.random_range(-half + m..half - m),
    ];
    let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let c = Cruiser::new(pos, r, [a.cos(), a.sin()], Notch::default());
    if carve {
        let (x, y) = (p.x.clone(), p.y.clone());
        p.retain(|i| (x[i] - c.pos[0]).hypot(y[i] - c.pos[1]) > c.radius);
    }
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: Some(c),
        time: 0.0,
    }
}

fn breakdown(sys: &System, det: &mut dyn Detector) -> Breakdown {
    let mut cand = Candidates::default();
    det.update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(
        sys,
        &cand,
        &LawContext::new(&ModelParams::default()),
        &mut b,
    );
    b
}

/// Largest per-particle relative force difference (particles with |F| above 1e-9
/// of the largest), including the cruiser's total force.
fn force_diff(a: &Breakdown, b: &Breakdown, n: usize) -> f64 {
    let fmax = (0..n)
        .map(|i| {
            let f = b.total(i);
            f[0].hypot(f[1])
        })
        .fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let (fa, fb) = (a.total(i), b.total(i));
        let m = fb[0].hypot(fb[1]);
        if m > 1e-9 * fmax {
            worst = worst.max((fa[0] - fb[0]).hypot(fa[1] - fb[1]) / m);
        }
    }
    let (ca, cb) = (a.cruiser_force, b.cruiser_force);
    let m = cb[0].hypot(cb[1]);
    if m > 0.0 {
        worst = worst.max((ca[0] - cb[0]).hypot(ca[1] - cb[1]) / m);
    }
    worst
}

fn max_gap(a: &System, b: &System) -> f64 {
    let (p, q) = (&a.particles, &b.particles);
    let mut g: f64 = 0.0;
    for i in 0..p.len() {
        g = g.max((p.x[i] - q.x[i]).abs()).max((p.y[i] - q.y[i]).abs());
    }
    let (c, d) = (a.cruiser.as_ref().unwrap(), b.cruiser.as_ref().unwrap());
    g.max((c.pos[0] - d.pos[0]).abs())
        .max((c.pos[1] - d.pos[1]).abs())
}

/// One head-on collision of two discs at `dt`, entry phase `phase`: `(e, t_c)`.
fn collide(di: f64, dj: f64, dt: f64, phase: f64) -> (f64, f64) {
    let dij = 0.5 * (di + dj);
    let (mi, mj) = (disc_mass(di), disc_mass(dj));
    let v0 = 0.1;
    let gap = 0.02 + phase * v0 * dt;
    let mut p = Particles::default();
    p.push(
        0,
        di,
        mi,
        [-0.5 * (dij + gap), 0.0],
        [v0 * mj / (mi + mj), 0.0],
    );
    p.push(
        1,
        dj,
        mj,
        [0.5 * (dij + gap), 0.0],
        [-v0 * mi / (mi + mj), 0.0],
    );
    let sys = System {
        sim_box: SimBox::new(100.0),
        particles: p,
        cruiser: None,
        time: 0.0,
    };
    let m = ModelParams {
        gravity: 0.0,
        dt,
        ..Default::default()
    };
    let mut sim = Simulation::new(sys, m, Box::new(VerletList::new(0.3)));
    let sep = |s: &Simulation| s.sys.particles.x[1] - s.sys.particles.x[0];
    let (mut r_prev, mut t_prev) = (sep(&sim), 0.0);
    let (mut t_in, mut t_out) = (f64::NAN, f64::NAN);
    for _ in 0..1_000_000 {
        sim.step();
        let (r, t) = (sep(&sim), sim.sys.time);
        if t_in.is_nan() && r < dij {
            t_in = t_prev + (r_prev - dij) / (r_prev - r) * (t - t_prev);
        } else if !t_in.is_nan() && r >= dij {
            t_out = t_prev + (dij - r_prev) / (r - r_prev) * (t - t_prev);
            break;
        }
        r_prev = r;
        t_prev = t;
    }
    let _ = sim.run(10);
    let p = &sim.sys.particles;
    ((p.vx[1] - p.vx[0]).abs() / v0, t_out - t_in)
}

/// Undamped dense lattice at g = 0: max |E - E0| and the fitted drift over `t_end`.
fn energy_band(nside: usize, dt: f64, t_end: f64) -> (f64, f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let a = 1.22;
    let side = nside as f64 * a;
    let mut p = Particles::default();
    for iy in 0..nside {
        for ix in 0..nside {
            let d = if rng.random_bool(0.5) { 1.0 } else { 1.4 };
            let x = -0.5 * side + (ix as f64 + 0.5) * a + rng.random_range(-0.05..0.05);
            let y = -0.5 * side + (iy as f64 + 0.5) * a + rng.random_range(-0.05..0.05);
            let v = [rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05)];
            p.push((iy * nside + ix) as u64, d, disc_mass(d), [x, y], v);
        }
    }
    let sys = System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: None,
        time: 0.0,
    };
    let m = ModelParams {
        damping: 0.0,
        gravity: 0.0,
        dt,
        ..Default::default()
    };
    let mut sim = Simulation::new(sys, m, Box::new(VerletList::new(0.3)));
    let every = (1.0 / dt).round() as u64;
    let e0 = sim.energies().total();
    let (mut dev, mut kin) = (Vec::new(), 0.0);
    for _ in 0..(t_end as u64) {
        if sim.run(every).is_err() {
            return (f64::NAN, f64::NAN, f64::NAN);
        }
        let e = sim.energies();
        kin += e.kinetic;
        dev.push((sim.sys.time, e.total() - e0));
    }
    let n = dev.len() as f64;
    let mt = dev.iter().map(|p| p.0).sum::<f64>() / n;
    let md = dev.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = dev.iter().map(|p| (p.0 - mt) * (p.1 - md)).sum();
    let sxx: f64 = dev.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let band = dev.iter().fold(0.0f64, |a, p| a.max(p.1.abs()));
    (band, (sxy / sxx * t_end).abs(), kin / n)
}

/// Two-disc column on the floor run to rest: relative errors of the wall and pair overlaps.
fn resting_column(d1: f64, d2: f64) -> (f64, f64) {
    let (side, g) = (20.0, 1e-3);
    let y1 = -0.5 * side + 0.5 * d1;
    let y2 = y1 + 0.5 * (d1 + d2) + 0.05;
    let mut p = Particles::default();
    p.push(0, d1, disc_mass(d1), [0.0, y1], [0.0; 2]);
    p.push(1, d2, disc_mass(d2), [0.0, y2], [0.0; 2]);
    let sys = System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: None,
        time: 0.0,
    };
    let m = ModelParams::default();
    let mut sim = Simulation::new(sys, m.clone(), Box::new(VerletList::new(0.3)));
    let _ = sim.run(200_000);
    let p = &sim.sys.particles;
    let wall = d1 - 2.0 * (p.y[0] + 0.5 * side);
    let pair = 0.5 * (d1 + d2) - (p.y[1] - p.y[0]);
    let (m1, m2) = (disc_mass(d1), disc_mass(d2));
    let wall_th = (m1 + m2) * g * d1 * d1 / m.eps_wall();
    let pair_th = m2 * g * (0.5 * (d1 + d2)).powi(2) / m.eps;
    ((wall / wall_th - 1.0).abs(), (pair / pair_th - 1.0).abs())
}

/// Run section 4.
pub fn run(s: &Settings) -> SectionResult {
    let mut r = SectionResult::default();
    let md = &mut r.markdown;

    // Forces on random packings.
    let seeds: Vec<u64> = if s.quick {
        vec![1, 2]
    } else {
        (1..=6).collect()
    };
    let (mut w_nat, mut w_every, mut w_am) = (0.0f64, 0.0f64, 0.0f64);
    for &seed in &seeds {
        for carve in [false, true] {
            let sys = random_system(seed, 600, 0.8, 0.1, 5.0, carve);
            let oracle = breakdown(&sys, &mut BruteForce::default());
            let n = sys.particles.len();
            w_nat = w_nat.max(force_diff(
                &breakdown(&sys, &mut VerletList::new(0.3)),
                &oracle,
                n,
            ));
            w_every = w_every.max(force_diff(
                &breakdown(&sys, &mut RapierDetector::new(&sys, RapierMode::EveryStep)),
                &oracle,
                n,
            ));
            w_am = w_am.max(force_diff(
                &breakdown(
                    &sys,
                    &mut RapierDetector::new(&sys, RapierMode::Amortised { skin: 0.3 }),
                ),
                &oracle,
                n,
            ));
        }
    }
    let note = format!("largest per-disc relative force difference to the all-pairs oracle over {} random packings (600 discs, phi 0.8, overlaps allowed, cruiser R = 5 with/without carving)", 2 * seeds.len());
    r.checks.push(Check::at_most(
        4,
        "agreement.forces.native",
        w_nat,
        1e-12,
        &note,
    ));
    r.checks.push(Check::at_most(
        4,
        "agreement.forces.rapier_every_step",
        w_every,
        1e-12,
        &note,
    ));
    r.checks.push(Check::at_most(
        4,
        "agreement.forces.rapier_amortised",
        w_am,
        1e-12,
        &note,
    ));
    let _ = writeln!(md, "Forces (same positions, per-disc totals against `BruteForce`): native {}, rapier every step {}, rapier amortised {}.\n",
        fmt_num(w_nat), fmt_num(w_every), fmt_num(w_am));

    // Trajectories.
    let steps = if s.quick { 1000 } else { 3000 };
    let mut sys = random_system(21, 400, 0.86, 0.4, 4.0, true);
    if let Some(c) = sys.cruiser.as_mut() {
        c.vel = [0.2 * c.heading[0], 0.2 * c.heading[1]];
    }
    let model = ModelParams::default();
    let mk = |d: Box<dyn Detector>| {
        let mut s = Simulation::new(sys.clone(), model.clone(), d);
        s.max_overlap = 1.5;
        s
    };
    let mut nat = mk(Box::new(VerletList::new(0.3)));
    let mut am = mk(Box::new(RapierDetector::new(
        &sys,
        RapierMode::Amortised { skin: 0.3 },
    )));
    let mut ev = mk(Box::new(RapierDetector::new(&sys, RapierMode::EveryStep)));
    let (mut ga, mut ge) = (0.0f64, 0.0f64);
    let mut failed = false;
    for _ in 0..steps / 100 {
        failed |= nat.run(100).is_err() | am.run(100).is_err() | ev.run(100).is_err();
        ga = ga.max(max_gap(&nat.sys, &am.sys));
        ge = ge.max(max_gap(&nat.sys, &ev.sys));
    }
    let g = if failed { f64::NAN } else { ga.max(ge) };
    r.checks.push(Check::at_most(4, "agreement.trajectory.rapier_vs_native", g, 1e-9,
        &format!("largest position difference over {steps} steps, 400 discs + moving cruiser, native vs rapier (both modes): round-off in the summation order, grown by chaos")));
    let _ = writeln!(md, "Trajectories ({steps} steps, 400 discs, phi 0.86, cruiser pushed at 0.2): native vs rapier amortised {}, vs rapier every step {} (rapier detections: amortised {}, every step {}).\n",
        fmt_num(ga), fmt_num(ge), am.detections(), ev.detections());

    // Restitution and contact time.
    let phases = if s.quick { 16 } else { 64 };
    let _ = writeln!(md, "| pair | dt | e analytic | worst rel. err e | limit 1.1 b dt/m_eff | t_c analytic | worst abs err t_c / dt |\n|---|---|---|---|---|---|---|");
    let dts: &[f64] = if s.quick { &[0.01] } else { &[0.01, 0.005] };
    let mut mean_err = Vec::new();
    for (name, di, dj) in [
        ("small-small", 1.0, 1.0),
        ("small-large", 1.0, 1.4),
        ("large-large", 1.4, 1.4),
    ] {
        let dij = 0.5 * (di + dj);
        let meff = disc_mass(di) * disc_mass(dj) / (disc_mass(di) + disc_mass(dj));
        let ts = ContactTimescale::new(1.0 / (dij * dij), 0.5, meff);
        for &dt in dts {
            let (mut we, mut wt, mut me) = (0.0f64, 0.0f64, 0.0);
            for k in 0..phases {
                let (e, tc) = collide(di, dj, dt, k as f64 / phases as f64);
                we = we.max((e / ts.restitution() - 1.0).abs());
                wt = wt.max((tc - ts.contact_time()).abs() / dt);
                me += (e / ts.restitution() - 1.0) / phases as f64;
            }
            let lim = 1.1 * 0.5 * dt / meff;
            let _ = writeln!(
                md,
                "| {name} | {dt} | {:.5} | {} | {} | {:.4} | {:.3} |",
                ts.restitution(),
                fmt_num(we),
                fmt_num(lim),
                ts.contact_time(),
                wt
            );
            if dt == 0.01 {
                r.checks.push(Check::at_most(4, &format!("analytic.restitution.{name}"), we, lim,
                    &format!("{name}, dt = 0.01: worst relative error of e over {phases} entry phases (limit: one step of the dashpot, 1.1 b dt / m_eff)")));
                r.checks.push(Check::at_most(
                    4,
                    &format!("analytic.contact_time.{name}"),
                    wt,
                    1.0,
                    &format!("{name}, dt = 0.01: worst |t_c - t_c^th| / dt over {phases} phases"),
                ));
            }
            mean_err.push((name, dt, me));
        }
    }
    if !s.quick {
        for name in ["small-small", "small-large", "large-large"] {
            let e: Vec<f64> = mean_err
                .iter()
                .filter(|x| x.0 == name)
                .map(|x| x.2.abs())
                .collect();
            let ord = (e[0] / e[1]).log2();
            let _ = writeln!(
                md,
                "\n{name}: order of the phase-mean restitution error 0.01 -> 0.005: {ord:.3}"
            );
            r.checks.push(Check::at_least(4, &format!("analytic.restitution_order.{name}"), ord, 0.9,
                &format!("{name}: log2 of the phase-mean e error ratio dt = 0.01 -> 0.005 (first order expected)")));
        }
    }

    // Energy conservation, order and drift.
    // The case of tests/energy.rs (shorter runs show the kink random walk as drift).
    let (nside, t_end) = (30, 1000.0);
    let (b1, d1, k1) = energy_band(nside, 0.01, t_end);
    let (b2, d2, _) = energy_band(nside, 0.005, t_end);
    let ord = (b1 / b2).log2();
    r.checks.push(Check::at_most(
        4,
        "analytic.energy_band_over_kinetic",
        b1 / k1,
        1e-4,
        &format!(
            "undamped {} discs, g = 0, dt = 0.01, t = {t_end}: max |E - E0| / <K>",
            nside * nside
        ),
    ));
    r.checks.push(Check::at_least(
        4,
        "analytic.energy_order",
        ord,
        1.7,
        "log2 of the energy band ratio dt = 0.01 -> 0.005 (second order)",
    ));
    r.checks.push(Check::at_most(
        4,
        "analytic.energy_drift_over_band",
        d1 / b1,
        1.0,
        "fitted secular drift over the run / the band: no drift",
    ));
    let _ = writeln!(md, "\nEnergy ({} discs, undamped, g = 0, t = {t_end}): band max|E - E0| = {} at dt = 0.01 ({} of <K> = {}), {} at dt = 0.005, order {ord:.3}; fitted drift {} and {}.\n",
        nside * nside, fmt_num(b1), fmt_num(b1 / k1), fmt_num(k1), fmt_num(b2), fmt_num(d1), fmt_num(d2));

    // Resting overlaps.
    let mut worst: f64 = 0.0;
    for (a, b) in [(1.0, 1.0), (1.0, 1.4), (1.4, 1.0), (1.4, 1.4)] {
        let (ew, ep) = resting_column(a, b);
        worst = worst.max(ew).max(ep);
    }
    r.checks.push(Check::at_most(4, "analytic.resting_overlap", worst, 1e-6,
        "two-disc columns on the floor at rest: worst relative error of the wall overlap (m1+m2) g d^2/eps_W and pair overlap m2 g d12^2/eps"));
    let _ = writeln!(
        md,
        "Resting overlaps (four two-disc columns): worst relative error {}.\n",
        fmt_num(worst)
    );
    r
}
