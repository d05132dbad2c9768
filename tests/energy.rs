//! Energy conservation of the undamped dynamics (velocity Verlet is symplectic).
//!
//! With every dashpot off (`b = 0`, no cruiser, so `b_C` plays no part) the model is
//! Hamiltonian: pair springs, box-wall springs (with the consistent wall potential
//! `eps_W / (4 d^2) delta^2`, whose gradient is the wall force) and gravity. Velocity
//! Verlet then keeps `E = K + V` within a bounded O(dt^2) band without drift. The
//! force laws have a kink where a contact opens (the spring force jumps in slope),
//! which only adds a small O(dt^2) random-walk term; the test measures both.

mod common;

use common::{model, order, simulation, system, Disc};
use cruiser::model::units::{D_LARGE, D_SMALL};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// 30 x 30 lattice, spacing 1.22, box side 36.6 (packing fraction ~ 0.78): random
/// sizes (50/50), positions jittered by up to 0.05 and random velocities up to 0.05
/// per component, so large-large neighbours overlap by ~ 0.18 and the packing is dense,
/// touching the walls and moving.
const N_SIDE: usize = 30;
const SPACING: f64 = 1.22;
const T_END: f64 = 1000.0;
/// g = 0: with g = 1e-3 the undamped lattice collapses under its weight, turning
/// ~2.4 energy units of gravity into heat within 100 time units, and the resulting
/// overlaps (> 0.5) trip the simulation's runaway-overlap check.
const G: f64 = 0.0;

fn packing(seed: u64) -> cruiser::model::system::System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = N_SIDE as f64 * SPACING;
    let mut discs = Vec::new();
    for iy in 0..N_SIDE {
        for ix in 0..N_SIDE {
            let d = if rng.random_bool(0.5) {
                D_SMALL
            } else {
                D_LARGE
            };
            let x = -0.5 * side + (ix as f64 + 0.5) * SPACING + rng.random_range(-0.05..0.05);
            let y = -0.5 * side + (iy as f64 + 0.5) * SPACING + rng.random_range(-0.05..0.05);
            let v = [rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05)];
            discs.push(Disc::new(d, [x, y], v));
        }
    }
    system(side, &discs, None)
}

/// Energy record of one run.
struct Record {
    e0: f64,
    kinetic_mean: f64,
    /// `(t, E - E0)` every 1 time unit.
    dev: Vec<(f64, f64)>,
}

impl Record {
    fn max_dev(&self, from: f64, to: f64) -> f64 {
        self.dev
            .iter()
            .filter(|(t, _)| *t >= from * T_END && *t <= to * T_END)
            .fold(0.0f64, |a, (_, d)| a.max(d.abs()))
    }
    /// Least-squares slope of `E - E0` against `t`.
    fn slope(&self) -> f64 {
        let n = self.dev.len() as f64;
        let mt = self.dev.iter().map(|p| p.0).sum::<f64>() / n;
        let md = self.dev.iter().map(|p| p.1).sum::<f64>() / n;
        let num: f64 = self.dev.iter().map(|p| (p.0 - mt) * (p.1 - md)).sum();
        let den: f64 = self.dev.iter().map(|p| (p.0 - mt).powi(2)).sum();
        num / den
    }
}

fn run(dt: f64) -> Record {
    let mut sim = simulation(packing(2024), model(0.0, G, dt));
    let every = (1.0 / dt).round() as u64;
    let steps = (T_END / dt).round() as u64;
    let e0 = sim.energies().total();
    let mut dev = Vec::new();
    let mut kin = 0.0;
    let mut worst_overlap: f64 = 0.0;
    for _ in 0..steps / every {
        sim.run(every).unwrap();
        worst_overlap = worst_overlap.max(sim.stats.max_overlap);
        let e = sim.energies();
        kin += e.kinetic;
        dev.push((sim.sys.time, e.total() - e0));
    }
    let kinetic_mean = kin / dev.len() as f64;
    println!("dt = {dt}: largest overlap seen {worst_overlap:.3}");
    Record {
        e0,
        kinetic_mean,
        dev,
    }
}

#[test]
fn undamped_dense_packing_conserves_energy_second_order_without_drift() {
    let dts = [0.01, 0.005];
    let recs: Vec<Record> = dts.iter().map(|&dt| run(dt)).collect();
    let mut max = Vec::new();
    for (dt, r) in dts.iter().zip(&recs) {
        let m = r.max_dev(0.0, 1.0);
        let (first, last) = (r.max_dev(0.0, 0.1), r.max_dev(0.9, 1.0));
        let slope = r.slope();
        println!(
            "dt = {dt}: {} steps, E0 = {:.6}, <K> = {:.4}; max |E - E0| = {m:.3e} \
             ({:.2e} of E0, {:.2e} of <K>); first tenth {first:.3e}, last tenth {last:.3e}; \
             fitted drift over the run {:.3e} ({:.2e} of <K>)",
            (T_END / dt).round(),
            r.e0,
            r.kinetic_mean,
            m / r.e0.abs(),
            m / r.kinetic_mean,
            slope * T_END,
            (slope * T_END).abs() / r.kinetic_mean,
        );
        max.push(m);
    }
    let p = order(max[0], max[1]);
    println!("measured order of max |E - E0|: {p:.3}");

    // Bounded error: the O((omega dt)^2) band, omega <= 2 (a small disc on a wall),
    // is ~4e-4 of a contact's energy; over the whole packing 1e-4 of <K> is ample.
    assert!(
        max[0] < 1e-4 * recs[0].kinetic_mean,
        "energy error {}",
        max[0]
    );
    // Second order: halving dt must cut the band by ~4 (order >= 1.7).
    assert!(p >= 1.7, "energy error order {p}");
    for (dt, r) in dts.iter().zip(&recs) {
        let (first, last) = (r.max_dev(0.0, 0.1), r.max_dev(0.9, 1.0));
        let drift = (r.slope() * T_END).abs();
        // No drift: the secular part over the whole run is no larger than the band,
        // and the last tenth's error grows less than a random walk would
        // (sqrt(10) ~ 3.2 times the first tenth's; a linear drift would give ~10).
        assert!(drift <= r.max_dev(0.0, 1.0), "dt = {dt}: drift {drift}");
        assert!(
            last <= 3.0 * first,
            "dt = {dt}: error grew from {first} to {last}"
        );
    }
    let (d0, d1) = (
        (recs[0].slope() * T_END).abs(),
        (recs[1].slope() * T_END).abs(),
    );
    assert!(
        d1 <= 0.25 * d0,
        "drift did not shrink with dt: {d0} -> {d1}"
    );
}
