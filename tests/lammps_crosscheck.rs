//! Cross-check against LAMMPS (`lmp`, Debian package `lammps`): the same initial
//! state integrated by our engine and by LAMMPS with the same model.
//!
//! These tests need `lmp`. Without it they FAIL with `LammpsMissing` and the
//! install hint in CI (`CI=true`, as `.ci/run` sets) or when `CRUISER_LMP` names
//! a binary: a missing reference must never look like agreement there. On a
//! machine without `lmp` outside CI they are skipped, said in one line
//! (`tests/common_skip`), so the README's test command passes on a fresh machine;
//! `missing_lmp_skips_outside_ci_and_fails_in_ci` checks both behaviours.
//!
//! The paper-size measurement behind validation/lammps/README.md is the ignored
//! test `lammps_divergence_paper_size_scene`:
//! `cargo test --release --test lammps_crosscheck -- --ignored --nocapture`.

mod common_skip;

use cruiser::io::lammps::{self, Comparison, DumpSchedule};
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::params::ModelParams;
use cruiser::model::system::System;

// The test states: bidisperse discs on a jittered lattice (with `a = 1.2` every
// small-large and large-large neighbour pair overlaps, the outer large discs touch
// the walls), and a cruiser pressed into it with an empty sector in front of the
// notch. Shared with `cruiser validate`.
use cruiser::commands::validation::lammps_check::{lattice, with_cruiser};

fn compare_or_fail(sys: &System, model: &ModelParams, steps: u64, s: DumpSchedule) -> Comparison {
    lammps::compare(sys, model, steps, s).unwrap_or_else(|e| panic!("LAMMPS cross-check: {e}"))
}

fn print_rows(c: &Comparison) {
    println!("  step    max|dx|     max|dv|    KE ours / lammps          PE ours / lammps");
    for r in &c.rows {
        println!(
            "{:6} {:10.3e} {:10.3e}  {:.15e} {:.15e}  {:.15e} {:.15e}",
            r.step,
            r.max_dx,
            r.max_dv,
            r.ours.kinetic,
            r.lammps.kinetic,
            r.ours.potential(),
            r.lammps.potential()
        );
    }
}

/// (b) At step 0 (same positions, same velocities) every particle's total force
/// from LAMMPS equals our `forces::Breakdown` total to round-off.
#[test]
fn initial_forces_match_breakdown_to_roundoff() {
    if !common_skip::lammps_available() {
        return;
    }
    let model = ModelParams::default();
    for (name, sys) in [
        ("lattice", lattice(18, 1.2, 0.05, 0.05, 1)),
        (
            "cruiser",
            with_cruiser(lattice(26, 1.2, 0.05, 0.05, 2), 4.0),
        ),
    ] {
        let run = lammps::run(&sys, &model, 0, DumpSchedule::Every(1))
            .unwrap_or_else(|e| panic!("LAMMPS cross-check: {e}"));
        assert_eq!(run.export.notch_dropped, sys.cruiser.is_some());
        assert!(!lammps::notch_would_matter(&sys));
        let a = lammps::force_agreement(&run, &sys, &model, &run.frames[0]);
        let b = lammps::our_breakdown(&sys, &model);
        let contacts = b.pair.iter().filter(|f| f[0] != 0.0 || f[1] != 0.0).count();
        println!(
            "{name}: {} discs, {a:?}, {contacts} discs with pair forces",
            sys.particles.len()
        );
        assert!(
            contacts > sys.particles.len() / 2,
            "scene has too few contacts"
        );
        if sys.cruiser.is_some() {
            assert!(b.energies.cruiser > 0.0, "no disc touches the cruiser body");
            assert!(a.cruiser_abs <= 1e-12 * a.max_force, "{a:?}");
        }
        assert!(b.energies.wall > 0.0, "no disc touches a wall");
        assert!(a.rel_to_max <= 1e-12, "{name}: {a:?}");
        assert!(a.max_rel <= 1e-10, "{name}: {a:?}");
    }
}

/// (a) Dense bidisperse discs under gravity, 2000 steps: the trajectories agree
/// to round-off grown by the dynamics' chaos.
#[test]
fn trajectory_matches_lammps_to_roundoff_growth() {
    if !common_skip::lammps_available() {
        return;
    }
    let model = ModelParams::default();
    let sys = lattice(18, 1.2, 0.05, 0.05, 1);
    let c = compare_or_fail(&sys, &model, 2000, DumpSchedule::Log);
    print_rows(&c);
    println!("initial forces {:?}", c.initial_forces);
    println!("growth rate {:?} / time unit", c.growth_rate(1e-14, 1e-4));
    assert!(c.max_dx_until(100) < 1e-12, "{}", c.max_dx_until(100));
    assert!(c.max_dx_until(2000) < 1e-9, "{}", c.max_dx_until(2000));
    let last = c.rows.last().unwrap();
    let rel = (last.ours.total() - last.lammps.total()).abs() / last.ours.total().abs();
    assert!(rel < 1e-9, "energy differs by {rel:e}");
}

/// A tilted gravity (`model.gravity_tilt`, the floor as an incline) is exported
/// as LAMMPS's gravity vector and the trajectories agree as without tilt.
#[test]
fn tilted_gravity_trajectory_matches_lammps() {
    if !common_skip::lammps_available() {
        return;
    }
    let model = ModelParams {
        gravity_tilt: 25.0,
        ..Default::default()
    };
    let sys = lattice(18, 1.2, 0.05, 0.05, 1);
    let c = compare_or_fail(&sys, &model, 2000, DumpSchedule::Log);
    print_rows(&c);
    assert!(c.max_dx_until(100) < 1e-12, "{}", c.max_dx_until(100));
    assert!(c.max_dx_until(2000) < 1e-9, "{}", c.max_dx_until(2000));
    // The tilt matters: the same run without it is far off.
    let flat = compare_or_fail(&sys, &ModelParams::default(), 2000, DumpSchedule::Log);
    let (a, b) = (
        &c.rows.last().unwrap().ours,
        &flat.rows.last().unwrap().ours,
    );
    assert!((a.total() - b.total()).abs() > 1e-6 * a.total().abs());
}

/// The tolerance of the trajectory tests has teeth: LAMMPS run with the damping
/// `b` off by one part in 10^6 leaves a trajectory difference far above 1e-9
/// after the same 2000 steps.
#[test]
fn crosscheck_detects_a_one_ppm_damping_error() {
    if !common_skip::lammps_available() {
        return;
    }
    let model = ModelParams::default();
    let off = ModelParams {
        damping: model.damping * (1.0 + 1e-6),
        ..Default::default()
    };
    let sys = lattice(18, 1.2, 0.05, 0.05, 1);
    let c = lammps::compare_with(&sys, &model, &off, 2000, DumpSchedule::Every(500))
        .unwrap_or_else(|e| panic!("LAMMPS cross-check: {e}"));
    for r in &c.rows {
        println!("{:6} {:10.3e}", r.step, r.max_dx);
    }
    assert!(c.max_dx_until(2000) > 1e-7, "{}", c.max_dx_until(2000));
}

/// (c) The cruiser (a plain disc for LAMMPS; ours keeps the notch, which no disc
/// reaches) pressed into the packing: body contacts and its motion agree too.
#[test]
fn cruiser_body_trajectory_matches_lammps() {
    if !common_skip::lammps_available() {
        return;
    }
    let model = ModelParams::default();
    let sys = with_cruiser(lattice(26, 1.2, 0.05, 0.05, 2), 4.0);
    let c = compare_or_fail(&sys, &model, 2000, DumpSchedule::Log);
    print_rows(&c);
    assert!(c.notch_dropped);
    assert!(
        c.rows
            .iter()
            .all(|r| !r.notch_active && r.ours.notch == 0.0),
        "a disc reached the notch: the comparison is void"
    );
    assert!(c.rows.iter().all(|r| r.ours.cruiser > 0.0));
    let cdx = c.rows.iter().map(|r| r.cruiser_dx).fold(0.0, f64::max);
    println!(
        "cruiser max |dx| {cdx:e}, particles {:e}",
        c.max_dx_until(2000)
    );
    assert!(c.max_dx_until(100) < 1e-12, "{}", c.max_dx_until(100));
    assert!(c.max_dx_until(2000) < 1e-9, "{}", c.max_dx_until(2000));
    assert!(cdx < 1e-9, "{cdx}");
}

/// The exported input carries the model's coefficients; no gravity fix at `g = 0`.
/// (Needs no `lmp`.)
#[test]
fn export_writes_model_coefficients() {
    let sys = with_cruiser(lattice(26, 1.2, 0.05, 0.05, 2), 4.0);
    let model = ModelParams::default();
    let e = lammps::export(&sys, &model, 10, DumpSchedule::Every(5)).unwrap();
    assert!(e.notch_dropped);
    assert_eq!(e.types.len(), 3);
    // small-large: k = 1/1.2^2, b = 0.5; large-cruiser: k = 1/(0.7 + 4)^2, undamped.
    let k_sl = 1.0 / (1.2f64 * 1.2);
    assert!(e
        .input
        .contains(&format!("pair_coeff 1 2 hooke {k_sl:e} 5e-1 ")));
    let k_lc = 1.0 / (4.7f64 * 4.7);
    assert!(e
        .input
        .contains(&format!("pair_coeff 2 3 hooke {k_lc:e} 0e0 ")));
    // Walls: k = 2 eps_W / d^2 = 4 / 1.4^2 for the large discs.
    let k_w = 4.0 / (1.4f64 * 1.4);
    assert!(e
        .input
        .contains(&format!("wall/gran granular hooke {k_w:e} 0.0")));
    assert!(e
        .input
        .contains("fix gravity all gravity 1e-3 vector 0e0 -1e0 0"));
    assert!(e.input.contains("set type 3 mass 6.4e1"));
    let no_g = ModelParams {
        gravity: 0.0,
        ..Default::default()
    };
    let e = lammps::export(&sys, &no_g, 10, DumpSchedule::Every(5)).unwrap();
    assert!(!e.input.contains("gravity"));
    assert_eq!(e.ids.len(), sys.particles.len());
}

/// The measurement of validation/lammps/README.md: the paper-size packing (4096
/// discs, `L = 75.6`, jittered lattice of pitch `L / 64`) under gravity, 10^5
/// steps, our engine against LAMMPS; then the same with the paper's cruiser
/// (`R = 0.1 L`, at `(-0.2 L, 0)` heading +x), 10^4 steps. Writes CSVs next to
/// the README.
#[test]
#[ignore = "paper-size measurement (minutes); run with --ignored --nocapture"]
fn lammps_divergence_paper_size_scene() {
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/lammps");
    std::fs::create_dir_all(&out).unwrap();
    let model = ModelParams::default();
    let side = 75.6;
    let sys = lattice(64, side / 64.0, 0.05, 0.05, 7);
    let c = compare_or_fail(&sys, &model, 100_000, DumpSchedule::Log);
    print_rows(&c);
    println!("initial forces {:?}", c.initial_forces);
    for (lo, hi) in [(1e-14, 1e-4), (1e-12, 1e-6)] {
        println!(
            "growth rate over max|dx| in [{lo:e}, {hi:e}]: {:?} / time unit",
            c.growth_rate(lo, hi)
        );
    }
    std::fs::write(out.join("no_cruiser.csv"), c.to_csv()).unwrap();

    let mut sys = lattice(64, side / 64.0, 0.05, 0.05, 7);
    let r = 0.1 * side;
    let c0 = [-0.2 * side, 0.0];
    let cr = Cruiser::new(c0, r, [1.0, 0.0], Notch::default());
    let (xs, ys) = (sys.particles.x.clone(), sys.particles.y.clone());
    sys.particles.retain(|i| {
        let dist = (xs[i] - c0[0]).hypot(ys[i] - c0[1]);
        let (u, w) = cr.frame([xs[i], ys[i]]);
        dist >= r + 0.3 && !(u > 0.0 && w.abs() < 3.0 && dist < r + 4.0)
    });
    sys.cruiser = Some(cr);
    let c = compare_or_fail(&sys, &model, 10_000, DumpSchedule::Log);
    print_rows(&c);
    println!("cruiser scene initial forces {:?}", c.initial_forces);
    for r in &c.rows {
        println!(
            "{:6} cruiser |dx| {:10.3e}  notch active {}",
            r.step, r.cruiser_dx, r.notch_active
        );
    }
    std::fs::write(out.join("cruiser.csv"), c.to_csv()).unwrap();
}

/// Without `lmp` (an empty PATH): outside CI the LAMMPS tests pass as skipped,
/// saying so with the install hint; with `CI=true` they fail with `LammpsMissing`.
#[test]
fn missing_lmp_skips_outside_ci_and_fails_in_ci() {
    let run = |ci: bool| {
        let mut c = std::process::Command::new(std::env::current_exe().unwrap());
        c.args([
            "--exact",
            "initial_forces_match_breakdown_to_roundoff",
            "--test-threads",
            "1",
        ])
        .env("PATH", "/nonexistent")
        .env_remove(cruiser::io::lammps::LMP_ENV)
        .env("CRUISER_SKIP_SAY_ALWAYS", "1");
        if ci {
            c.env("CI", "true");
        } else {
            c.env_remove("CI");
        }
        let o = c.output().unwrap();
        let text =
            String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        (o.status.success(), text)
    };
    let (ok, text) = run(false);
    assert!(ok, "{text}");
    assert!(
        text.contains("SKIPPED") && text.contains("Debian package `lammps`"),
        "{text}"
    );
    assert!(text.contains("1 passed"), "{text}");
    let (ok, text) = run(true);
    assert!(!ok, "{text}");
    assert!(
        text.contains("LammpsMissing") && text.contains("1 failed"),
        "{text}"
    );
}
