//! Cross-check of the frictional model against LAMMPS (`lmp`, Debian package
//! `lammps`): Cundall-Strack tangential springs with Coulomb's cap and disc
//! rotation, `pair_style granular ... tangential linear_history` and `fix wall/gran
//! granular ... tangential linear_history` in LAMMPS (the mapping is in
//! `src/io/lammps/` and validation/lammps/README.md).
//!
//! Like `tests/lammps_crosscheck.rs`, these tests FAIL with `LammpsMissing` and
//! the install hint when `lmp` is missing in CI (skipped, said in one line,
//! outside CI): a missing reference must never look
//! like agreement.
//!
//! Our law runs with `convention = "lammps"` (LAMMPS's lever arms and setup
//! evaluation): with it the two codes integrate the same equations and agree to
//! round-off. Our default convention differs from LAMMPS's measurably, which
//! `default_convention_differs_from_lammps_beyond_roundoff` records.

mod common_skip;

use cruiser::commands::validation::lammps_check::lattice;
use cruiser::io::lammps::{self, Comparison, DumpSchedule};
use cruiser::model::friction::{Convention, FrictionModel};
use cruiser::model::params::ModelParams;
use cruiser::model::system::System;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Steps of every trajectory comparison.
const STEPS: u64 = 2000;

/// `mu = 0.5` for particle-particle and particle-wall contacts, other parameters
/// at their defaults (`kt_ratio = 2/7`, `gt_ratio = 1/2`), gravity on, in the
/// given convention.
fn frictional(convention: Convention) -> ModelParams {
    ModelParams {
        friction: FrictionModel {
            convention,
            ..FrictionModel::uniform(0.5)
        },
        ..Default::default()
    }
}

/// 256 bidisperse discs on a jittered 16 x 16 lattice of pitch `a` with random
/// velocities in `[-0.05, 0.05]` and spins in `[-0.1, 0.1]`. Pitch 1.6 (loose):
/// no disc touches another or a wall at step 0, contacts form, stick and slide
/// as the discs collide and fall; pitch 1.2 (dense): every large-large and
/// small-large neighbour pair and the outer large discs on the walls overlap from
/// step 0, so the first force (zero histories) is exercised too.
fn scene(a: f64, seed: u64) -> (System, Vec<f64>) {
    let sys = lattice(16, a, 0.05, 0.05, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
    let omega = (0..sys.particles.len())
        .map(|_| 0.1 * rng.random_range(-1.0..1.0))
        .collect();
    (sys, omega)
}

fn compare(
    sys: &System,
    omega: &[f64],
    ours: &ModelParams,
    theirs: &ModelParams,
    schedule: DumpSchedule,
) -> Comparison {
    lammps::compare_state(sys, Some(omega), ours, theirs, STEPS, schedule)
        .unwrap_or_else(|e| panic!("LAMMPS cross-check: {e}"))
}

fn max_until(c: &Comparison, step: u64, f: fn(&lammps::CompareRow) -> f64) -> f64 {
    c.rows
        .iter()
        .filter(|r| r.step <= step)
        .map(f)
        .fold(0.0, f64::max)
}

fn print_rows(c: &Comparison) {
    println!("  step    max|dx|     max|dv|     max|dw|");
    for r in &c.rows {
        println!(
            "{:6} {:10.3e} {:10.3e} {:10.3e}",
            r.step, r.max_dx, r.max_dv, r.max_dw
        );
    }
    println!(
        "initial forces {:?}\ncontact-steps {:?}, steps with sliding {}",
        c.initial_forces, c.contact_steps, c.steps_with_sliding
    );
}

/// Loose and dense frictional packings under gravity, 2000 steps: positions,
/// velocities and spins agree with LAMMPS to round-off grown by the dynamics'
/// chaos (the limits are those of the frictionless cross-check), while many
/// contacts stick and many slide (the Coulomb cap acts throughout).
#[test]
fn frictional_trajectory_matches_lammps_to_roundoff_growth() {
    if !common_skip::lammps_available() {
        return;
    }
    let model = frictional(Convention::Lammps);
    for (name, a, seed) in [("loose", 1.6, 3), ("dense", 1.2, 4)] {
        let (sys, omega) = scene(a, seed);
        let t = std::time::Instant::now();
        let c = compare(&sys, &omega, &model, &model, DumpSchedule::Log);
        println!("{name} ({} discs, {:?}):", sys.particles.len(), t.elapsed());
        print_rows(&c);
        assert!(!c.convention_differs);
        let f = c.initial_forces;
        assert!(f.rel_to_max <= 1e-12, "{name}: {f:?}");
        assert!(
            f.torque_abs <= 1e-12 * f.max_force.max(1e-300),
            "{name}: {f:?}"
        );
        for (what, get) in [
            ("dx", (|r| r.max_dx) as fn(&lammps::CompareRow) -> f64),
            ("dv", |r| r.max_dv),
            ("dw", |r| r.max_dw),
        ] {
            let (early, late) = (max_until(&c, 100, get), max_until(&c, STEPS, get));
            assert!(early < 1e-12, "{name}: max |{what}| to step 100: {early:e}");
            assert!(
                late < 1e-9,
                "{name}: max |{what}| to step {STEPS}: {late:e}"
            );
        }
        if a < 1.5 {
            // Dense: friction acts from step 0 (torques of the first forces).
            assert!(f.max_torque > 1e-3, "{name}: {f:?}");
        }
        // Both regimes of the tangential law are exercised, at pairs and walls.
        let cs = c.contact_steps;
        for (kind, n) in [("pair", cs.pair), ("wall", cs.wall)] {
            println!(
                "{name}: {kind} contact-steps {} touching, {} sliding",
                n.touching, n.sliding
            );
            assert!(n.sliding >= 100, "{name}: too little {kind} sliding: {n:?}");
            assert!(
                n.touching - n.sliding >= 1000,
                "{name}: too little {kind} sticking: {n:?}"
            );
        }
        assert!(c.steps_with_sliding >= STEPS / 2, "{name}");
    }
}

/// The tolerance has teeth for the friction mapping: LAMMPS run with `k_t`,
/// `gamma_t` or `mu` off by one part in 10^6 leaves a trajectory difference well above the
/// 1e-9 of the agreement test after the same 2000 steps (measured 1.3e-7 to
/// 7e-7: a relative error r shows as ~0.1-0.7 r).
#[test]
fn friction_crosscheck_detects_one_ppm_parameter_errors() {
    if !common_skip::lammps_available() {
        return;
    }
    let model = frictional(Convention::Lammps);
    let (sys, omega) = scene(1.6, 3);
    let off = |f: &dyn Fn(&mut FrictionModel)| {
        let mut m = model.clone();
        f(&mut m.friction);
        m
    };
    let r = 1.0 + 1e-6;
    for (name, theirs) in [
        (
            "k_t",
            off(&|f| {
                f.pair.kt_ratio *= r;
                f.wall.kt_ratio *= r;
            }),
        ),
        ("gamma_t", off(&|f| f.pair.gt_ratio *= r)),
        (
            "mu",
            off(&|f| {
                f.pair.mu *= r;
                f.wall.mu *= r;
            }),
        ),
        ("wall mu", off(&|f| f.wall.mu *= r)),
        ("wall k_t", off(&|f| f.wall.kt_ratio *= r)),
    ] {
        let c = compare(&sys, &omega, &model, &theirs, DumpSchedule::Every(500));
        let dx = c.max_dx_until(STEPS);
        let dw = max_until(&c, STEPS, |r| r.max_dw);
        println!("{name} x (1 + 1e-6): max |dx| {dx:.3e}, max |dw| {dw:.3e}");
        assert!(dx > 2e-8, "{name}: {dx:e}");
    }
}

/// Our default convention (contact-point lever arms, a first force that
/// accumulates the history as a step would) is not LAMMPS's: the export says so,
/// and the trajectories differ from the first step on, by far more than
/// round-off (the measurement of validation/lammps/README.md).
#[test]
fn default_convention_differs_from_lammps_beyond_roundoff() {
    if !common_skip::lammps_available() {
        return;
    }
    let ours = frictional(Convention::Contact);
    let theirs = frictional(Convention::Lammps);
    let (sys, omega) = scene(1.6, 3);
    let c = compare(&sys, &omega, &ours, &theirs, DumpSchedule::Log);
    print_rows(&c);
    assert!(c.convention_differs);
    let dx = c.max_dx_until(STEPS);
    let dw = max_until(&c, STEPS, |r| r.max_dw);
    println!("default convention: max |dx| {dx:.3e}, max |dw| {dw:.3e} by step {STEPS}");
    assert!(dx > 1e-4, "{dx:e}");
}

/// The frictional export carries the friction parameters (no `lmp` needed).
#[test]
fn export_writes_friction_coefficients() {
    let mut model = frictional(Convention::Lammps);
    model.friction.pair.kt_ratio = 0.3;
    model.friction.pair.gt_ratio = 0.25;
    model.friction.wall.mu = 0.7;
    let (sys, omega) = scene(1.2, 4);
    let e = lammps::export_state(&sys, Some(&omega), &model, 10, DumpSchedule::Every(5)).unwrap();
    // Small-large: k_n = 1/1.2^2, b = 0.5, k_t = 0.3 k_n, x_gammat = 0.25, mu = 0.5.
    let k_sl = 1.0 / (1.2f64 * 1.2);
    let kt_sl = 0.3 * k_sl;
    assert!(e.input.contains(&format!(
        "pair_coeff 1 2 hooke {k_sl:e} 5e-1 tangential linear_history {kt_sl:e} 2.5e-1 5e-1 damping velocity"
    )));
    // Walls (large discs): k = 2 eps_W / d^2 = 4 / 1.4^2, k_t = 2/7 k, mu = 0.7.
    let k_w = 4.0 / (1.4f64 * 1.4);
    let kt_w = 2.0 / 7.0 * k_w;
    assert!(e.input.contains(&format!(
        "wall/gran granular hooke {k_w:e} 0.0 tangential linear_history {kt_w:e} 5e-1 7e-1 damping velocity"
    )));
    assert!(e.input.contains("fix nve all nve/sphere disc"));
    assert!(e.input.contains("omegaz tqz"));
    // Initial spins in the Velocities section (atom k is the k-th id).
    let order = sys.particles.order_by_id();
    let w = omega[order[0]];
    assert!(e.data.contains(&format!(" 0 0 0 {w:e}\n")));
    // Without friction nothing has history.
    let e = lammps::export(&sys, &ModelParams::default(), 10, DumpSchedule::Every(5)).unwrap();
    assert!(!e.input.contains("linear_history"));
    assert!(!e.convention_differs);
}

/// The cruiser body (a plain disc for LAMMPS, its notch out of reach) with
/// friction `mu = 0.5` on its contacts too, held without rotation (`fix nve` in
/// LAMMPS) and free to rotate (`nve/sphere disc`, `I = m_C R^2 / 2`): the
/// particles and the cruiser agree with LAMMPS to round-off.
#[test]
fn frictional_cruiser_body_matches_lammps() {
    if !common_skip::lammps_available() {
        return;
    }
    use cruiser::commands::validation::lammps_check::with_cruiser;
    for rotates in [false, true] {
        let mut model = frictional(Convention::Lammps);
        model.friction.cruiser_rotates = rotates;
        let sys = with_cruiser(lattice(26, 1.2, 0.05, 0.05, 2), 4.0);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let omega: Vec<f64> = (0..sys.particles.len())
            .map(|_| 0.1 * rng.random_range(-1.0..1.0))
            .collect();
        let e =
            lammps::export_state(&sys, Some(&omega), &model, 10, DumpSchedule::Every(5)).unwrap();
        assert_eq!(e.input.contains("fix nve_body body nve"), !rotates);
        let c = compare(&sys, &omega, &model, &model, DumpSchedule::Log);
        println!("cruiser rotates: {rotates}");
        print_rows(&c);
        assert!(c.notch_dropped);
        assert!(c
            .rows
            .iter()
            .all(|r| !r.notch_active && r.ours.notch == 0.0));
        let body = c.contact_steps.cruiser;
        assert!(body.touching >= 1000 && body.sliding >= 10, "{body:?}");
        let cdx = c.rows.iter().map(|r| r.cruiser_dx).fold(0.0, f64::max);
        let cdw = c.rows.iter().map(|r| r.cruiser_dw).fold(0.0, f64::max);
        let spin = c.rows.last().unwrap().cruiser_omega;
        println!("cruiser max |dx| {cdx:e}, max |dw| {cdw:e}, final omega_C {spin:e}");
        assert_eq!(spin != 0.0, rotates, "omega_C = {spin}");
        for (what, v) in [
            ("dx", c.max_dx_until(STEPS)),
            ("dw", max_until(&c, STEPS, |r| r.max_dw)),
            ("cruiser dx", cdx),
            ("cruiser dw", cdw),
        ] {
            assert!(v < 1e-9, "rotates {rotates}: max |{what}| {v:e}");
        }
    }
}
