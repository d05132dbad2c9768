//! Two-disc head-on collisions against the analytic damped linear oscillator.
//!
//! For the spring-dashpot pair law `F = k delta - b v_n` with `k = eps / d_ij^2` and
//! reduced mass `m_eff`, the overlap obeys `m_eff x'' + b x' + k x = 0` while in
//! contact, so the contact lasts half a damped period and the rebound speed is
//! reduced by the classic restitution factor:
//! `omega_0 = sqrt(k / m_eff)`, `zeta = b / (2 sqrt(k m_eff))`,
//! `t_c = pi / (omega_0 sqrt(1 - zeta^2))`, `e = exp(-pi zeta / sqrt(1 - zeta^2))`.
//! The formulas are written out here (not taken from `ContactTimescale`) so that the
//! test checks the crate's helper too.

mod common;

use common::{m_eff, model, order, rel_err, simulation, system, Disc};
use cruiser::model::params::ContactTimescale;
use cruiser::model::units::{D_LARGE, D_SMALL, EPS};

const B: f64 = 0.5;

/// Signed relative errors of `(e, t_c)` over a sweep of entry phases.
#[derive(Debug, Clone, Copy)]
struct Sweep {
    /// Mean over phases (the systematic error).
    mean: [f64; 2],
    /// Largest over phases.
    max: [f64; 2],
    /// Smallest over phases.
    min: [f64; 2],
}

impl Sweep {
    fn worst(&self, q: usize) -> f64 {
        self.max[q].abs().max(self.min[q].abs())
    }
}

fn sweep(di: f64, dj: f64, dt: f64) -> Sweep {
    let (e_th, tc_th) = analytic(di, dj);
    let mut s = Sweep {
        mean: [0.0; 2],
        max: [f64::MIN; 2],
        min: [f64::MAX; 2],
    };
    for k in 0..PHASES {
        let (e, tc) = collide(di, dj, dt, k as f64 / PHASES as f64);
        let err = [e / e_th - 1.0, tc / tc_th - 1.0];
        for (q, &x) in err.iter().enumerate() {
            s.max[q] = s.max[q].max(x);
            s.min[q] = s.min[q].min(x);
            s.mean[q] += x / PHASES as f64;
        }
    }
    s
}

/// Analytic `(e, t_c)` for two discs of diameters `di`, `dj`.
fn analytic(di: f64, dj: f64) -> (f64, f64) {
    let dij = 0.5 * (di + dj);
    let k = EPS / (dij * dij);
    let m = m_eff(di, dj);
    let omega0 = (k / m).sqrt();
    let zeta = B / (2.0 * (k * m).sqrt());
    let s = (1.0 - zeta * zeta).sqrt();
    let e = (-std::f64::consts::PI * zeta / s).exp();
    let tc = std::f64::consts::PI / (omega0 * s);
    (e, tc)
}

/// Relative approach speed.
const V0: f64 = 0.1;
/// Collisions per time step, spread evenly over the phase of the first contact
/// relative to the step grid.
const PHASES: usize = 128;

/// Measured `(e, t_c)` of one head-on collision at time step `dt`.
///
/// The dashpot force jumps from 0 to `b v` when contact starts (and from `-b v`
/// to 0 when it ends), and the integrator only sees it at whole steps, so a single
/// collision's error depends on where the contact starts within a step (`phase`
/// in [0, 1)); it is O(dt) for every phase but not monotonic in dt for one phase.
/// The discs start `0.02 + phase * V0 * dt` apart on the x axis in a 100 x 100 box (walls > 45 away),
/// g = 0, approaching at relative speed 0.1 with zero total momentum. `t_c` is the
/// time between the linearly interpolated crossings of `r = d_ij` on the way in
/// and on the way out; `e` compares the free-flight relative speeds before and after.
fn collide(di: f64, dj: f64, dt: f64, phase: f64) -> (f64, f64) {
    let dij = 0.5 * (di + dj);
    let (mi, mj) = (di * di, dj * dj);
    let gap = 0.02 + phase * V0 * dt;
    let xi = -0.5 * (dij + gap);
    let xj = 0.5 * (dij + gap);
    let v0 = V0;
    let vi = v0 * mj / (mi + mj);
    let vj = -v0 * mi / (mi + mj);
    let sys = system(
        100.0,
        &[
            Disc::new(di, [xi, 0.0], [vi, 0.0]),
            Disc::new(dj, [xj, 0.0], [vj, 0.0]),
        ],
        None,
    );
    let mut sim = simulation(sys, model(B, 0.0, dt));
    let v_before = sim.sys.particles.vx[1] - sim.sys.particles.vx[0];
    let sep =
        |s: &cruiser::engine::simulation::Simulation| s.sys.particles.x[1] - s.sys.particles.x[0];

    let mut r_prev = sep(&sim);
    let mut t_prev = sim.sys.time;
    let mut t_in = None;
    let mut t_out = None;
    for _ in 0..10_000_000u64 {
        sim.step();
        let r = sep(&sim);
        let t = sim.sys.time;
        if t_in.is_none() && r < dij {
            t_in = Some(t_prev + (r_prev - dij) / (r_prev - r) * (t - t_prev));
        } else if t_in.is_some() && r >= dij {
            t_out = Some(t_prev + (dij - r_prev) / (r - r_prev) * (t - t_prev));
            break;
        }
        r_prev = r;
        t_prev = t;
    }
    let (t_in, t_out) = (t_in.expect("no contact"), t_out.expect("no separation"));
    // Free flight after separation: the velocity no longer changes.
    sim.run(10).unwrap();
    let p = &sim.sys.particles;
    let v_after = p.vx[1] - p.vx[0];
    assert!(v_after > 0.0, "discs did not separate: v_after = {v_after}");
    assert_eq!(p.vy[0], 0.0, "head-on collision left the axis");
    (v_after.abs() / v_before.abs(), t_out - t_in)
}

const PAIRS: [(&str, f64, f64); 3] = [
    ("small-small", D_SMALL, D_SMALL),
    ("small-large", D_SMALL, D_LARGE),
    ("large-large", D_LARGE, D_LARGE),
];

#[test]
fn analytic_formulas_match_contact_timescale_helper() {
    for (name, di, dj) in PAIRS {
        let dij = 0.5 * (di + dj);
        let ts = ContactTimescale::new(EPS / (dij * dij), B, m_eff(di, dj));
        let (e, tc) = analytic(di, dj);
        assert!(rel_err(ts.restitution(), e) < 1e-14, "{name}");
        assert!(rel_err(ts.contact_time(), tc) < 1e-14, "{name}");
    }
}

const DTS: [f64; 3] = [0.01, 0.005, 0.0025];

/// Restitution against `e = exp(-pi zeta / sqrt(1 - zeta^2))`.
///
/// What the integrator does to `e`, to first order in `dt`:
/// - a systematic error (the dashpot sees the half-step velocity, LAMMPS-style):
///   the phase-averaged signed error must be O(dt), i.e. halve when dt halves;
/// - a phase jump: depending on where the contact starts within a step, the
///   discrete contact ends one force evaluation earlier or later, i.e. the
///   separating dashpot force `-b v_out` acts for one step `dt` more or less. That
///   changes `v_out` by the relative amount `b dt / m_eff`, so over all phases the
///   error spans exactly that width (checked to 2 %) and the worst phase is at most
///   that far from the analytic value (checked with 10 % slack).
///
/// Because of the phase jump, a single collision's error is O(dt) but not
/// monotonic in dt; "halves when dt halves" is asserted for the phase average,
/// with 10 % slack for the O(dt^2) remainder and the finite phase sampling
/// (measured ratios 1.95-2.02).
#[test]
fn restitution_matches_damped_oscillator_and_converges_first_order() {
    for (name, di, dj) in PAIRS {
        let (e_th, _) = analytic(di, dj);
        let jump: Vec<f64> = DTS.iter().map(|&dt| B * dt / m_eff(di, dj)).collect();
        let s: Vec<Sweep> = DTS.iter().map(|&dt| sweep(di, dj, dt)).collect();
        for (k, dt) in DTS.iter().enumerate() {
            println!(
                "{name}: e = {e_th:.6}, dt = {dt}: rel. error in e over {PHASES} phases: \
                 mean {:+.3e}, worst {:.3e}, range [{:+.3e}, {:+.3e}], width / (b dt / m_eff) = {:.4}",
                s[k].mean[0],
                s[k].worst(0),
                s[k].min[0],
                s[k].max[0],
                (s[k].max[0] - s[k].min[0]) / jump[k],
            );
        }
        println!(
            "{name}: measured order of the mean error in e: {:.3} (0.01 -> 0.005), {:.3} (0.005 -> 0.0025)",
            order(s[0].mean[0].abs(), s[1].mean[0].abs()),
            order(s[1].mean[0].abs(), s[2].mean[0].abs()),
        );
        assert!(
            s[0].worst(0) < 1e-2,
            "{name}: rel. error in e {} at dt = 0.01",
            s[0].worst(0)
        );
        for k in 0..3 {
            let width = s[k].max[0] - s[k].min[0];
            assert!(
                rel_err(width, jump[k]) < 0.02,
                "{name}, dt = {}: phase spread {width} vs b dt / m_eff = {}",
                DTS[k],
                jump[k]
            );
            assert!(
                s[k].worst(0) <= 1.1 * jump[k],
                "{name}, dt = {}: worst error {} above b dt / m_eff = {}",
                DTS[k],
                s[k].worst(0),
                jump[k]
            );
        }
        for k in 0..2 {
            assert!(
                s[k + 1].mean[0].abs() <= 0.55 * s[k].mean[0].abs(),
                "{name}: mean error did not halve from dt = {} to {}: {} -> {}",
                DTS[k],
                DTS[k + 1],
                s[k].mean[0],
                s[k + 1].mean[0]
            );
        }
    }
}

/// Contact time against half a damped period, `t_c = pi / (omega_0 sqrt(1 - zeta^2))`.
///
/// The crossings of `r = d_ij` are interpolated within a step, so the only error
/// left is the integrator's. Tolerance: the contact switching and the half-step
/// dashpot each shift the discrete contact by a fraction of a step, so the worst
/// phase must be within one step, `|t_c - t_c^th| < dt` (measured: about dt/2), and
/// the error must be first order (halve, 10 % slack, when dt halves).
#[test]
fn contact_time_matches_half_damped_period() {
    for (name, di, dj) in PAIRS {
        let (_, tc_th) = analytic(di, dj);
        let s: Vec<Sweep> = DTS.iter().map(|&dt| sweep(di, dj, dt)).collect();
        for (k, dt) in DTS.iter().enumerate() {
            println!(
                "{name}: t_c = {tc_th:.6}, dt = {dt}: rel. error in t_c over {PHASES} phases: \
                 mean {:+.3e}, worst {:.3e}; worst |t_c - t_c^th| / dt = {:.3}",
                s[k].mean[1],
                s[k].worst(1),
                s[k].worst(1) * tc_th / dt,
            );
        }
        println!(
            "{name}: measured order of the worst t_c error: {:.3}, {:.3}",
            order(s[0].worst(1), s[1].worst(1)),
            order(s[1].worst(1), s[2].worst(1)),
        );
        for k in 0..3 {
            assert!(
                s[k].worst(1) * tc_th < DTS[k],
                "{name}, dt = {}: t_c off by more than one step: rel. error {}",
                DTS[k],
                s[k].worst(1)
            );
        }
        for k in 0..2 {
            assert!(
                s[k + 1].worst(1) <= 0.55 * s[k].worst(1),
                "{name}: t_c error did not halve: {} -> {}",
                s[k].worst(1),
                s[k + 1].worst(1)
            );
        }
    }
}
