//! Protocol-layer tests (MODEL.md, Protocol): preparation (removed count, no
//! overlap after FIRE, force balance after settling), the relaxation time limit,
//! resumable and thread-/shard-independent campaigns, the forward step of one
//! ejection, refusal of a mixed output directory, and the `scenario` CLI.
//!
//! Scenes are small (600 discs, see `common_protocol::scene`); prepared
//! configurations are computed once per process and copied into each test's
//! output directory as the campaign's own `prepared/` cache.

mod common_protocol;

use common_protocol::*;
use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::brute_force::BruteForce;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::forces::{accumulate, Breakdown, LawContext};
use cruiser::io::scenario::Scenario;
use cruiser::io::state_file;
use cruiser::model::system::System;
use cruiser::protocol::campaign::{self, RunId, Shard};
use cruiser::protocol::{config_rng, fire, layout, placement, prepare, simulation};
use std::f64::consts::PI;
use std::process::Command;

// ---------------------------------------------------------------- preparation

/// Expected number of centres within `R` of the cruiser: each species is uniform
/// on the square `|x|, |y| < L/2 - d/2` (placement keeps a radius off the walls),
/// so `E[removed] = sum_k N_k pi R^2 / (L - d_k)^2` when the disc is inside that
/// square; the variance is that of a sum of binomials.
fn expected_removed(sc: &Scenario) -> (f64, f64) {
    let l = sc.packing.box_side();
    let r = sc.cruiser.radius_fraction * l;
    let mut mean = 0.0;
    let mut var = 0.0;
    for (n, d) in [
        (sc.packing.n_small, sc.packing.d_small),
        (sc.packing.n_large, sc.packing.d_large),
    ] {
        let p = PI * r * r / ((l - d) * (l - d));
        mean += n as f64 * p;
        var += n as f64 * p * (1.0 - p);
    }
    (mean, var)
}

#[test]
fn removed_count_matches_the_covered_area() {
    for sc in [scene(), Scenario::default()] {
        let l = sc.packing.box_side();
        let r = sc.cruiser.radius_fraction * l;
        let n = (sc.packing.n_small + sc.packing.n_large) as f64;
        let naive = n * PI * r * r / (l * l);
        let (mean, var) = expected_removed(&sc);
        let k = 100;
        let mut total = 0usize;
        for c in 0..k {
            let mut rng = config_rng(sc.seed, c);
            let mut sys = placement::random_packing(&sc.packing, &mut rng);
            let before = sys.particles.len();
            let cr = sc.cruiser.build(l);
            let removed = placement::insert_cruiser(&mut sys, cr.clone());
            assert_eq!(before - sys.particles.len(), removed);
            // Every survivor is at least R from the centre.
            for i in 0..sys.particles.len() {
                let dr = (sys.particles.x[i] - cr.pos[0]).hypot(sys.particles.y[i] - cr.pos[1]);
                assert!(dr >= cr.radius, "particle {i} left inside the cruiser");
            }
            // A single configuration is within 5 sigma.
            assert!(
                (removed as f64 - mean).abs() < 5.0 * var.sqrt() + 1.0,
                "config {c}: removed {removed}, expected {mean:.1}"
            );
            total += removed;
        }
        let got = total as f64 / k as f64;
        let sigma_mean = (var / k as f64).sqrt();
        eprintln!(
            "{}: mean removed {got:.2} over {k} configurations; expected {mean:.2} +- {sigma_mean:.2} (N pi R^2/L^2 = {naive:.2})",
            sc.name
        );
        assert!((got - mean).abs() < 4.0 * sigma_mean, "{got} vs {mean}");
        // And near the spec's N pi R^2 / L^2 (differs only by the wall margin).
        assert!((got / naive - 1.0).abs() < 0.12, "{got} vs {naive}");
    }
    // The prepared configurations report the same counts as a fresh insertion.
    let sc = scene();
    for c in 0..CACHED_CONFIGS {
        let rep = prep_report(prepared_cache(), c);
        let mut rng = config_rng(sc.seed, c);
        let mut sys = placement::random_packing(&sc.packing, &mut rng);
        let cr = sc.cruiser.build(sys.sim_box.side);
        let removed = placement::insert_cruiser(&mut sys, cr);
        assert_eq!(rep["removed"], removed.to_string(), "config {c}");
        assert_eq!(rep["particles"], sys.particles.len().to_string());
    }
}

/// Point-to-segment distance in the plane.
fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let t = ((ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1])).clamp(0.0, 1.0);
    (ap[0] - t * ab[0]).hypot(ap[1] - t * ab[1])
}

/// Largest relative overlaps (pairs, box walls, cruiser) by brute force and plain
/// geometry, MODEL.md's channel rule written out in the cruiser frame.
fn brute_overlaps(sys: &System) -> (f64, f64, f64) {
    let p = &sys.particles;
    let n = p.len();
    let half = 0.5 * sys.sim_box.side;
    let (mut pair, mut wall, mut cru) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        for j in i + 1..n {
            let dij = 0.5 * (p.d[i] + p.d[j]);
            let r = (p.x[i] - p.x[j]).hypot(p.y[i] - p.y[j]);
            pair = pair.max((dij - r) / dij);
        }
        for h in [half + p.x[i], half - p.x[i], half + p.y[i], half - p.y[i]] {
            wall = wall.max((p.d[i] - 2.0 * h) / p.d[i]);
        }
        if let Some(c) = &sys.cruiser {
            let (e, r) = (c.heading, c.radius);
            let (dx, dy) = (p.x[i] - c.pos[0], p.y[i] - c.pos[1]);
            let u = dx * e[0] + dy * e[1];
            let w = -dx * e[1] + dy * e[0];
            let (hw, dp) = (0.5 * c.notch.width, c.notch.depth);
            if w.abs() < hw && u > r - dp {
                let u1 = (r * r - hw * hw).sqrt();
                let h = seg_dist([u, w], [r - dp, -hw], [r - dp, hw])
                    .min(seg_dist([u, w], [r - dp, hw], [u1, hw]))
                    .min(seg_dist([u, w], [r - dp, -hw], [u1, -hw]));
                cru = cru.max((p.d[i] - 2.0 * h) / p.d[i]);
            } else {
                let dic = 0.5 * p.d[i] + r;
                cru = cru.max((dic - dx.hypot(dy)) / dic);
            }
        }
    }
    (pair, wall, cru)
}

#[test]
fn no_overlap_left_after_fire() {
    // Steps 1-3 of `prepare`, replayed with the public pieces; the replay is
    // checked against the cache's report (same FIRE step count), then the FIRE
    // state is checked by brute force over all pairs, walls and the cruiser.
    let sc = scene();
    let tol = sc.fire.overlap_tolerance;
    for c in [0, 1] {
        let mut rng = config_rng(sc.seed, c);
        let mut sys = placement::random_packing(&sc.packing, &mut rng);
        let (pair0, _, _) = brute_overlaps(&sys);
        let mut cr = sc.cruiser.build(sys.sim_box.side);
        cr.fixed = true;
        let start = cr.pos;
        placement::insert_cruiser(&mut sys, cr);
        let mut fs = sc.clone();
        fs.model.gravity = 0.0;
        fs.model.damping = 0.0;
        let mut sim = simulation(&fs, sys).unwrap();
        let rep = fire::minimise(&mut sim, &sc.fire);
        assert!(rep.converged, "config {c}: {rep:?}");
        let cached = prep_report(prepared_cache(), c);
        assert_eq!(
            cached["fire_steps"],
            rep.steps.to_string(),
            "replay differs from prepare"
        );
        let (pair, wall, cru) = brute_overlaps(&sim.sys);
        eprintln!(
            "config {c}: FIRE {} steps; largest relative overlap before {pair0:.3}, after: pair {pair:.2e}, wall {wall:.2e}, cruiser {cru:.2e} (tolerance {tol:.0e})",
            rep.steps
        );
        assert!(pair0 > 0.5, "the random placement should overlap heavily");
        assert!(
            pair <= tol && wall <= tol && cru <= tol,
            "{pair} {wall} {cru}"
        );
        assert!((rep.max_overlap - pair.max(wall).max(cru)).abs() <= 1e-12);
        let cr = sim.sys.cruiser.as_ref().unwrap();
        assert_eq!(cr.pos, start, "the cruiser is held during overlap removal");
        assert!(sim
            .sys
            .particles
            .vx
            .iter()
            .chain(&sim.sys.particles.vy)
            .all(|&v| v == 0.0));
    }
}

/// Wall forces on the particles, computed directly from the image law:
/// (floor, ceiling, net x of the side walls).
fn wall_forces(sys: &System, eps_w: f64) -> (f64, f64, f64) {
    let p = &sys.particles;
    let half = 0.5 * sys.sim_box.side;
    let (mut floor, mut ceiling, mut sides) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        let k = eps_w / (p.d[i] * p.d[i]);
        let push = |h: f64| k * (p.d[i] - 2.0 * h).max(0.0);
        floor += push(p.y[i] + half);
        ceiling += push(half - p.y[i]);
        sides += push(p.x[i] + half) - push(half - p.x[i]);
    }
    (floor, ceiling, sides)
}

/// Total weight of particles and cruiser.
fn weight(sys: &System, g: f64) -> f64 {
    g * (sys.particles.m.iter().sum::<f64>() + sys.cruiser.as_ref().map_or(0.0, |c| c.mass))
}

fn prepared_state(c: u32) -> System {
    state_file::read(&prepared_cache().join(format!("prepared/config_{c:03}.csv"))).unwrap()
}

#[test]
fn settled_packing_is_in_instantaneous_force_balance() {
    // MODEL.md's eta criterion alone stops while a slowly damped collective
    // oscillation is left on the undamped walls: the floor force is then off the
    // weight by 0.1-0.5 % (see `settled_packing_floor_carries_the_weight_on_average`
    // for the time average). With `protocol.force_balance_tolerance = 2e-4` the
    // settling goes on until |sum F| / W < 2e-4 over a whole check interval; then
    // the floor force on the particles (computed directly from the image law) is
    // the total weight within 1e-3, the side walls cancel and the ceiling carries
    // nothing.
    let mut sc = scene();
    sc.protocol.force_balance_tolerance = Some(2e-4);
    sc.protocol.settle_max_time = 20_000.0;
    sc.validate().unwrap();
    for c in 0..2 {
        let (sys, rep) = prepare(&sc, c, &mut |_, _, _| {}).unwrap();
        assert!(rep.relax.converged, "config {c}: {:?}", rep.relax);
        assert!(rep.relax.imbalance < 1e-3, "config {c}: {:?}", rep.relax);
        let (floor, ceiling, sides) = wall_forces(&sys, sc.model.eps_wall());
        let w = weight(&sys, sc.model.gravity);
        let err = (floor - w).abs() / w;
        eprintln!(
            "config {c}: settled in {} steps; floor {floor:.6}, weight {w:.6}, relative error {err:.2e}, sides {sides:.2e}",
            rep.relax.steps
        );
        assert!(err < 1e-3, "config {c}: floor {floor} vs weight {w}");
        assert!(sides.abs() < 1e-3 * w);
        assert_eq!(ceiling, 0.0);
    }
    // The criterion can fail: an unreachable tolerance hits the time limit and is
    // reported as not converged (eta alone would have converged, see the cache).
    let mut strict = scene();
    strict.protocol.force_balance_tolerance = Some(1e-12);
    strict.protocol.settle_max_time = 4.0 * strict.protocol.check_interval;
    strict.validate().unwrap();
    let (_, rep) = prepare(&strict, 0, &mut |_, _, _| {}).unwrap();
    assert!(!rep.relax.converged, "{:?}", rep.relax);
    assert!(rep.relax.imbalance > 1e-12);
}

#[test]
fn settled_packing_floor_carries_the_weight_on_average() {
    // The settled packing, run on for 2000 time units: the time-averaged floor
    // force on the particles (image law, computed directly) equals the total
    // weight (particles + cruiser) within 1e-3 relative, the side walls cancel on
    // average and the ceiling is never touched. (Instantaneously the residual
    // oscillation left by the eta criterion is ~1% off: see the ignored test.)
    // Also: forces::Breakdown (brute force) gives the same wall force.
    let sc = scene();
    let eps_w = sc.model.eps_wall();
    let g = sc.model.gravity;
    for c in 0..2 {
        let rep = prep_report(prepared_cache(), c);
        assert_eq!(rep["relax_converged"], "true", "config {c} did not settle");
        let sys = prepared_state(c);
        let w = weight(&sys, g);
        let (floor0, _, _) = wall_forces(&sys, eps_w);
        let mut det = BruteForce::default();
        let mut cand = Candidates::default();
        det.update(&sys, &mut cand);
        let mut b = Breakdown::new(sys.particles.len());
        accumulate(&sys, &cand, &LawContext::new(&sc.model), &mut b);
        let wall_y: f64 = b.wall.iter().map(|f| f[1]).sum();
        assert!(
            (wall_y - floor0).abs() <= 1e-9 * floor0,
            "{wall_y} vs {floor0}"
        );

        let mut sim = simulation(&sc, sys).unwrap();
        let steps = 200_000u64;
        let (mut floor, mut sides, mut ceiling) = (0.0, 0.0, 0.0f64);
        for _ in 0..steps {
            sim.step();
            let (f, ce, s) = wall_forces(&sim.sys, eps_w);
            floor += f;
            sides += s;
            ceiling = ceiling.max(ce);
        }
        let (floor, sides) = (floor / steps as f64, sides / steps as f64);
        let err = (floor - w).abs() / w;
        eprintln!(
            "config {c}: at the stop floor {floor0:.6} (error {:.2e}); averaged over 2000 tau floor {floor:.6}, weight {w:.6}, relative error {err:.2e}, side walls {sides:.2e}",
            (floor0 - w).abs() / w
        );
        assert!(
            err < 1e-3,
            "config {c}: mean floor force {floor} vs weight {w}"
        );
        assert!(sides.abs() < 1e-3 * w, "{sides}");
        assert_eq!(ceiling, 0.0);
    }
}

// ------------------------------------------------------------- relaxation limit

#[test]
fn relaxation_time_limit_is_reported() {
    let mut sc = scene();
    sc.protocol.max_time = 2.0 * sc.protocol.check_interval; // 10000 steps
    sc.protocol.settle_max_time = sc.protocol.max_time;
    sc.validate().unwrap();
    let limit = (sc.protocol.max_time / sc.model.dt).round() as u64;

    // Preparation: the settling stops at the limit and says so.
    let t = tempfile::tempdir().unwrap();
    campaign::prepared(&sc, 0, t.path(), &indicatif::ProgressBar::hidden()).unwrap();
    let rep = prep_report(t.path(), 0);
    assert_eq!(rep["relax_converged"], "false");
    assert_eq!(rep["relax_steps"], limit.to_string());
    let eta: f64 = rep["relax_eta"].parse().unwrap();
    assert!(eta.is_finite() && eta >= sc.protocol.tolerance, "{eta}");

    // An ejection: the summary row, summary.csv and SUMMARY text say so.
    let t = dir_with_cache();
    sc.protocol.deltas = vec![0.5];
    sc.protocol.ejections = 1;
    let rows = run(&sc, t.path(), 1, None).unwrap();
    assert_eq!(rows.len(), 1);
    let r = &rows[0];
    assert!(!r.converged);
    assert_eq!(r.relax_steps, limit);
    assert!((r.relax_time - sc.protocol.max_time).abs() < 1e-6);
    assert!(r.eta >= sc.protocol.tolerance);
    let agg = aggregate_files(&sc, t.path());
    let summary = text(t.path(), "summary.csv");
    let row = summary.lines().nth(1).unwrap();
    let header: Vec<&str> = summary.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "converged").unwrap();
    assert_eq!(row.split(',').nth(col), Some("false"), "{row}");
    let st = campaign::summary_text(&sc, &agg);
    assert!(st.contains("1 relaxation(s) hit the time limit"), "{st}");
}

// --------------------------------------------------------------------- resume

#[test]
fn resumed_campaign_is_bit_identical() {
    let sc = scene();
    let a = reference();
    let a_runs = files(a, "runs");
    let a_summary = text(a, "summary.csv");
    assert_eq!(a_summary.lines().count(), 1 + 2 * 3);

    let b = dir_with_cache();
    let b = b.path();
    // A run killed after its first ejection...
    let mut one = sc.clone();
    one.protocol.ejections = 1;
    run(&one, b, 2, None).unwrap();
    // ...resumed, and killed again after ejection 2...
    let mut two = sc.clone();
    two.protocol.ejections = 2;
    run(&two, b, 2, None).unwrap();
    // ...this time between writes of ejection 3: its series and state are on disk
    // (here stale garbage, which must not be trusted), its summary row is not.
    for d in &sc.protocol.deltas {
        let rd = layout::run_dir(b, 0, *d);
        assert!(rd.join("ejection_002.csv").exists() && rd.join("state_002.csv").exists());
        assert!(
            !rd.join("state_001.csv").exists(),
            "only the latest state is kept"
        );
        std::fs::copy(rd.join("state_002.csv"), rd.join("state_003.csv")).unwrap();
        std::fs::write(rd.join("series_003.csv"), "t,force_e\n0,").unwrap();
    }
    let rows = run(&sc, b, 2, None).unwrap();
    assert_eq!(rows.len(), 6);
    aggregate_files(&sc, b);
    assert_eq!(text(b, "summary.csv"), a_summary);
    assert_same_files(&a_runs, &files(b, "runs"), "resumed after kills");

    // A completed run whose last summary row is deleted: rerun, identical again.
    let rd = layout::run_dir(b, 0, 3.5);
    std::fs::remove_file(rd.join("ejection_003.csv")).unwrap();
    let agg = campaign::aggregate(&sc, b);
    assert_eq!(agg.incomplete.len(), 1);
    run(&sc, b, 2, None).expect("rerun after losing the last summary row");
    aggregate_files(&sc, b);
    assert_eq!(text(b, "summary.csv"), a_summary);
    assert_same_files(
        &a_runs,
        &files(b, "runs"),
        "rerun after deleting ejection_003",
    );
}

#[test]
fn thread_count_does_not_change_results() {
    let sc = scene();
    let a = reference(); // two threads
    let t = dir_with_cache();
    run(&sc, t.path(), 1, None).unwrap();
    aggregate_files(&sc, t.path());
    for f in ["summary.csv", "ensemble.csv"] {
        assert_eq!(text(t.path(), f), text(a, f), "{f}");
    }
    assert_same_files(
        &files(a, "runs"),
        &files(t.path(), "runs"),
        "threads 1 vs 2",
    );
}

#[test]
fn shards_aggregate_to_the_unsharded_result_and_missing_runs_are_listed() {
    let sc = scene();
    let a = reference();
    let t = dir_with_cache();
    let s = t.path();
    run(&sc, s, 1, Some("0/2".parse::<Shard>().unwrap())).unwrap();
    let agg = campaign::aggregate(&sc, s);
    // Runs in order (c0, 0.5), (c0, 3.5): shard 0/2 did the first only.
    assert_eq!(
        agg.incomplete,
        vec![(
            RunId {
                configuration: 0,
                delta: 3.5
            },
            0
        )]
    );
    assert_eq!(agg.rows.len(), 3);
    let st = campaign::summary_text(&sc, &agg);
    assert!(
        st.contains("incomplete runs") && st.contains("config 0 delta 3.5: 0 of 3"),
        "{st}"
    );

    run(&sc, s, 1, Some("1/2".parse::<Shard>().unwrap())).unwrap();
    let agg = aggregate_files(&sc, s);
    assert!(agg.incomplete.is_empty());
    for f in ["summary.csv", "ensemble.csv"] {
        assert_eq!(text(s, f), text(a, f), "{f}");
    }
    assert_same_files(&files(a, "runs"), &files(s, "runs"), "shards vs unsharded");
}

// ------------------------------------------------------------ forward motion

#[test]
fn one_ejection_moves_the_cruiser_forward() {
    // Every cached configuration, one ejection at delta = 0.5 (the strongest of
    // the paper's shifts; at delta = 2 a single ejection can go backwards).
    let mut sc = scene();
    sc.protocol.configurations = CACHED_CONFIGS;
    sc.protocol.deltas = vec![0.5];
    sc.protocol.ejections = 1;
    let t = dir_with_cache();
    let rows = run(&sc, t.path(), 2, None).unwrap();
    assert_eq!(rows.len(), CACHED_CONFIGS as usize);
    let mut min = f64::INFINITY;
    for r in &rows {
        eprintln!(
            "config {} delta {}: n = {}, displacement {:.4} d_s, peak velocity {:.2e}, relaxed in {} tau (converged {})",
            r.configuration, r.delta, r.ejected, r.displacement, r.peak_velocity, r.relax_time, r.converged
        );
        assert!(r.ejected >= 1, "nothing in the pocket: {r:?}");
        // The cruiser's own position, independently of the summary row.
        let st = state_file::read(
            &layout::run_dir(t.path(), r.configuration, r.delta).join("state_001.csv"),
        )
        .unwrap();
        let x0 = state_file::read(
            &t.path()
                .join(format!("prepared/config_{:03}.csv", r.configuration)),
        )
        .unwrap()
        .cruiser
        .unwrap()
        .pos;
        let c = st.cruiser.unwrap();
        let disp = (c.pos[0] - x0[0]) * c.heading[0] + (c.pos[1] - x0[1]) * c.heading[1];
        assert!((disp - r.displacement).abs() < 1e-12);
        assert!(r.peak_velocity > 0.0);
        min = min.min(disp);
    }
    eprintln!("smallest single-ejection displacement: {min:.4} d_s");
    assert!(
        min > 0.05,
        "a single ejection must move the cruiser forward: {min}"
    );
}

// --------------------------------------------------------- mixed directories

#[test]
fn a_different_scenario_in_an_existing_directory_is_refused() {
    let sc = scene();
    let t = tempfile::tempdir().unwrap();
    std::fs::write(
        t.path().join("scenario.toml"),
        toml::to_string(&sc).unwrap(),
    )
    .unwrap();
    let mut other = sc.clone();
    other.model.gravity = 2e-3;
    let err = run(&other, t.path(), 1, None).unwrap_err().to_string();
    assert!(
        err.contains("different scenario") && err.contains(&t.path().display().to_string()),
        "{err}"
    );
    // Nothing was started, and the stored scenario is untouched.
    assert!(!t.path().join("prepared").exists() && !t.path().join("runs").exists());
    let kept = Scenario::load(&t.path().join("scenario.toml")).unwrap();
    assert_eq!(kept.model.gravity, sc.model.gravity);
    // A different seed is a different scenario too.
    let mut seeded = sc.clone();
    seeded.seed += 1;
    assert!(run(&seeded, t.path(), 1, None).is_err());
}

// ----------------------------------------------------------------------- CLI

fn cli() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cruiser"));
    c.current_dir(crate_root());
    c
}

#[test]
fn cli_scenario_writes_results_and_names_bad_keys() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("out");
    let o = cli()
        .args([
            "scenario",
            "small-horizontal.toml",
            "--quiet",
            "--configurations",
            "1",
        ])
        .args(["--deltas", "0.5", "--ejections", "1", "--output"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("scenarios/small-horizontal.toml"),
        "{stderr}"
    );
    for f in [
        "summary.csv",
        "ensemble.csv",
        "SUMMARY.txt",
        "scenario.toml",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let summary = text(&out, "summary.csv");
    assert_eq!(summary.lines().count(), 2, "{summary}");
    assert!(summary.lines().next().unwrap() == cruiser::analysis::ensemble::SUMMARY_HEADER);
    // Figure (b) (displacement and n against N) and figure (a) (one ejection).
    for f in ["displacement_vs_n.svg", "series_delta0.5.svg"] {
        let s = std::fs::read_to_string(out.join("plots").join(f)).unwrap();
        assert!(s.contains("<svg"), "{f}");
    }
    let fig_b = text(&out, "plots/displacement_vs_n.svg");
    assert!(fig_b.contains("particles ejected n") && fig_b.contains("displacement along e"));
    assert!(text(&out, "SUMMARY.txt").contains("delta 0.5: after N = 1"));

    // A bad key: non-zero exit, the key on stderr.
    let bad = t.path().join("bad.toml");
    std::fs::write(&bad, "version = 1\n[protocol]\nejectoins = 3\n").unwrap();
    let o = cli()
        .arg("scenario")
        .arg(&bad)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        stderr.contains("ejectoins") && stderr.contains("bad.toml"),
        "{stderr}"
    );
    // A value out of range: the full key.
    std::fs::write(&bad, "version = 1\n[protocol]\ntolerance = 2.0\n").unwrap();
    let o = cli()
        .arg("scenario")
        .arg(&bad)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("protocol.tolerance"), "{stderr}");
    // A name that is neither a file nor in scenarios/.
    let o = cli()
        .args(["scenario", "no-such-scene.toml", "--quiet"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such-scene.toml"));
}

// ------------------------------------------------------------ failed runs

#[test]
fn a_failed_configuration_does_not_stop_the_others() {
    // Configuration 1's prepared state is tampered with: its cruiser is moved so
    // that it overlaps the floor, which the model has no law for. Both of its
    // runs must stop with that reason recorded, while configuration 0 finishes;
    // a rerun skips the recorded failures and changes nothing.
    let mut sc = scene();
    sc.protocol.configurations = 2;
    sc.protocol.ejections = 1;
    sc.validate().unwrap();
    let t = dir_with_cache();
    let p1 = t.path().join("prepared/config_001.csv");
    let mut sys = state_file::read(&p1).unwrap();
    let half = 0.5 * sys.sim_box.side;
    let c = sys.cruiser.as_mut().unwrap();
    c.pos = [0.0, -half + 0.99 * c.radius];
    state_file::write(&sys, &p1).unwrap();

    let opt = campaign::CampaignOptions {
        out: t.path().to_path_buf(),
        threads: 2,
        shard: None,
        progress: false,
    };
    let outcome = campaign::run_campaign(&sc, &opt).unwrap();
    assert_eq!(outcome.failures.len(), 2, "{:?}", outcome.failures);
    for f in &outcome.failures {
        assert_eq!(f.configuration, 1);
        assert!(f.reason.contains("touches the box wall"), "{f}");
        let file = layout::run_failure_path(t.path(), 1, f.delta.unwrap());
        assert!(std::fs::read_to_string(file)
            .unwrap()
            .contains("touches the box wall"));
    }
    assert_eq!(outcome.rows.len(), sc.protocol.deltas.len());
    assert!(outcome.rows.iter().all(|r| r.configuration == 0));
    let agg = aggregate_files(&sc, t.path());
    assert_eq!(agg.failures, outcome.failures);
    let text = campaign::summary_text(&sc, &agg);
    assert!(
        text.contains("FAILED") && text.contains("config 1 delta 0.5"),
        "{text}"
    );

    let before = files(t.path(), "runs");
    let again = campaign::run_campaign(&sc, &opt).unwrap();
    assert_eq!(again.failures, outcome.failures);
    assert_eq!(again.rows.len(), outcome.rows.len());
    assert_same_files(&before, &files(t.path(), "runs"), "rerun after failures");
}

#[test]
fn a_failed_preparation_is_recorded_and_skipped() {
    // FIRE limited to 10 steps with `stop_if_unconverged`: every preparation fails
    // by setting, not by a file error, so the campaign reports them and returns.
    let mut sc = scene();
    sc.protocol.configurations = 2;
    sc.fire.max_steps = 10;
    sc.fire.stop_if_unconverged = true;
    sc.validate().unwrap();
    let t = tempfile::tempdir().unwrap();
    let rows = campaign::run_campaign(
        &sc,
        &campaign::CampaignOptions {
            out: t.path().to_path_buf(),
            threads: 1,
            shard: None,
            progress: false,
        },
    )
    .unwrap();
    assert!(rows.rows.is_empty());
    assert_eq!(rows.failures.len(), 2);
    for (c, f) in rows.failures.iter().enumerate() {
        assert_eq!((f.configuration, f.delta), (c as u32, None));
        assert!(f.reason.contains("overlap removal did not converge"), "{f}");
        assert!(layout::prepared_failure_path(t.path(), c as u32).exists());
        assert!(!layout::prepared_path(t.path(), c as u32).exists());
    }
    let agg = campaign::aggregate(&sc, t.path());
    assert_eq!(agg.failures, rows.failures);
}

#[test]
fn held_cruiser_settles_at_its_start_point_and_is_released() {
    // `protocol.hold_cruiser_while_settling`: the packing settles around the
    // cruiser, which stays exactly at its start point and is handed to the
    // ejections free and at rest. Without it (MODEL.md) the cruiser, denser than
    // the loose packing, sinks during the settling.
    let mut sc = scene();
    sc.protocol.hold_cruiser_while_settling = true;
    sc.validate().unwrap();
    let (sys, rep) = prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
    assert!(rep.relax.converged);
    let c = sys.cruiser.as_ref().unwrap();
    let start = sc.cruiser.build(sys.sim_box.side).pos;
    assert_eq!(c.pos, start);
    assert_eq!(c.vel, [0.0, 0.0]);
    assert!(!c.fixed);
    let free = prepared_state(0);
    let cf = free.cruiser.as_ref().unwrap();
    eprintln!(
        "free cruiser sank {:.3} d_s during the settling",
        start[1] - cf.pos[1]
    );
    assert!(start[1] - cf.pos[1] > 0.1, "{:?} vs {start:?}", cf.pos);
}

#[test]
fn rapier_preparation_skin_changes_no_bit() {
    // The preparation runs rapier at its settling skin (0.3) unless the scene sets
    // one; the relaxations keep the tuned 0.6. Premise: any rapier skin gives the
    // same trajectory, so the prepared state equals the one prepared at 0.6
    // throughout (what every rapier preparation before issue 17 computed), bit
    // for bit, and the state prepared at the settling skin named explicitly.
    use cruiser::engine::detection::rapier::RapierDetector;
    use cruiser::engine::detection::Backend;
    let mut sc = scene();
    sc.backend = Backend::Rapier;
    let bits = |s: &System| {
        let p = &s.particles;
        let c = s.cruiser.as_ref().unwrap();
        let mut v: Vec<u64> = (0..p.len())
            .flat_map(|i| [p.x[i], p.y[i], p.vx[i], p.vy[i]])
            .chain(c.pos.into_iter().chain(c.vel))
            .map(f64::to_bits)
            .collect();
        v.push(p.len() as u64);
        v
    };
    let (default, rep) = prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
    assert!(rep.relax.steps > 1000, "a real settling: {:?}", rep.relax);
    for skin in [RapierDetector::TUNED_SKIN, RapierDetector::SETTLING_SKIN] {
        let mut s = sc.clone();
        s.detection.skin = Some(skin);
        let (other, rep2) = prepare(&s, 0, &mut |_, _, _| {}).unwrap();
        assert_eq!(rep2.relax.steps, rep.relax.steps, "skin {skin}");
        assert!(bits(&other) == bits(&default), "skin {skin}: states differ");
    }
}

#[test]
fn a_short_last_round_runs_together_and_changes_no_byte() {
    // Three configurations at one delta on two cores: the preparations and the
    // runs each leave a last round of one, so all three start together
    // (`campaign::last_round`). One thread must write the same files.
    let mut sc = scene();
    sc.protocol.configurations = 3;
    sc.protocol.deltas = vec![3.5];
    sc.protocol.ejections = 1;
    sc.validate().unwrap();
    let run = |threads: usize| {
        let t = dir_with_cache();
        let opt = campaign::CampaignOptions {
            out: t.path().to_path_buf(),
            threads,
            shard: None,
            progress: false,
        };
        let outcome = campaign::run_campaign(&sc, &opt).unwrap();
        assert!(outcome.failures.is_empty(), "{:?}", outcome.failures);
        assert_eq!(outcome.rows.len(), 3);
        t
    };
    let (two, one) = (run(2), run(1));
    assert_same_files(
        &files(two.path(), "runs"),
        &files(one.path(), "runs"),
        "runs on two cores against one",
    );
    // The prepared states too (their reports differ in the wall-time column).
    for c in 0..3 {
        let state = format!("prepared/config_{c:03}.csv");
        assert!(
            text(two.path(), &state) == text(one.path(), &state),
            "{state}"
        );
    }
}
