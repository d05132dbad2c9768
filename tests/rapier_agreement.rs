//! The rapier detector against the native Verlet list and the brute-force oracle:
//! forces on random and extreme configurations, no missed contact over a long
//! amortised run, trajectories.
//!
//! Every expected value here comes from an independent backend (native or brute
//! force) evaluated through the same shared force loop; nothing is hard-coded from
//! the code under test.

use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::brute_force::BruteForce;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::detection::native::VerletList;
use cruiser::engine::detection::rapier::{
    missing_contacts, CruiserPart, RapierContact, RapierDetector, RapierMode,
};
use cruiser::engine::forces::{accumulate, Breakdown, LawContext};
use cruiser::engine::simulation::Simulation;
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::params::ModelParams;
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::walls::SimBox;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const REL: f64 = 1e-12;
const ABS: f64 = 1e-14;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= ABS.max(REL * a.abs().max(b.abs()))
}

/// `n` discs (d = 1 or 1.4, m = d^2), uniform in a box of packing fraction `phi`
/// (overlaps allowed), random velocities of scale `v`, optional cruiser of radius
/// `r` at a random spot with a random heading. `carve`: remove the centres within `R`.
fn random_system(
    seed: u64,
    n: usize,
    phi: f64,
    v: f64,
    cruiser_r: Option<f64>,
    carve: bool,
) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ds: Vec<f64> = (0..n)
        .map(|_| if rng.random::<bool>() { 1.0 } else { 1.4 })
        .collect();
    let sum_d2: f64 = ds.iter().map(|d| d * d).sum();
    let side = SimBox::side_for_packing_fraction(sum_d2, phi);
    let half = 0.5 * side;
    let mut p = Particles::default();
    for (k, &d) in ds.iter().enumerate() {
        let pos = [rng.random_range(-half..half), rng.random_range(-half..half)];
        let vel = [rng.random_range(-v..=v), rng.random_range(-v..=v)];
        p.push(k as u64, d, d * d, pos, vel);
    }
    let cruiser = cruiser_r.map(|r| {
        let m = r + 1.5;
        let pos = [
            rng.random_range(-half + m..half - m),
            rng.random_range(-half + m..half - m),
        ];
        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        Cruiser::new(pos, r, [a.cos(), a.sin()], Notch::default())
    });
    if let (true, Some(c)) = (carve, &cruiser) {
        let (x, y) = (p.x.clone(), p.y.clone());
        p.retain(|i| (x[i] - c.pos[0]).hypot(y[i] - c.pos[1]) > c.radius);
    }
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser,
        time: 0.0,
    }
}

fn breakdown(sys: &System, det: &mut dyn Detector) -> (Breakdown, Candidates) {
    breakdown_with(sys, det, &ModelParams::default())
}

fn breakdown_with(
    sys: &System,
    det: &mut dyn Detector,
    model: &ModelParams,
) -> (Breakdown, Candidates) {
    let mut cand = Candidates::default();
    det.update(sys, &mut cand);
    let ctx = LawContext::new(model);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &ctx, &mut b);
    (b, cand)
}

/// Largest deviations found: `[deviation / tolerance, absolute deviation]`.
fn compare(sys: &System, a: &Breakdown, b: &Breakdown, what: &str) -> [f64; 2] {
    let mut worst = [0.0f64; 2];
    let mut check = |x: f64, y: f64, label: &dyn Fn() -> String| {
        let dev = (x - y).abs();
        worst[0] = worst[0].max(dev / ABS.max(REL * x.abs().max(y.abs())));
        worst[1] = worst[1].max(dev);
        assert!(close(x, y), "{what}: {} differ: {x:e} vs {y:e}", label());
    };
    for i in 0..sys.particles.len() {
        let (fa, fb) = (a.total(i), b.total(i));
        for k in 0..2 {
            check(fa[k], fb[k], &|| format!("particle {i} force[{k}]"));
        }
        for (ta, tb, name) in [
            (&a.pair, &b.pair, "pair"),
            (&a.wall, &b.wall, "wall"),
            (&a.body, &b.body, "body"),
            (&a.notch, &b.notch, "notch"),
        ] {
            for k in 0..2 {
                check(ta[i][k], tb[i][k], &|| format!("particle {i} {name}[{k}]"));
            }
        }
    }
    for k in 0..2 {
        check(a.cruiser_force[k], b.cruiser_force[k], &|| {
            format!("cruiser force[{k}]")
        });
    }
    let (ea, eb) = (a.energies, b.energies);
    for (x, y, name) in [
        (ea.pair, eb.pair, "V_pair"),
        (ea.wall, eb.wall, "V_wall"),
        (ea.cruiser, eb.cruiser, "V_cruiser"),
        (ea.notch, eb.notch, "V_notch"),
    ] {
        check(x, y, &|| name.to_string());
    }
    worst
}

fn wmax(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0].max(b[0]), a[1].max(b[1])]
}

fn modes() -> [RapierMode; 3] {
    [
        RapierMode::EveryStep,
        RapierMode::Amortised { skin: 0.3 },
        RapierMode::Amortised { skin: 1e-3 },
    ]
}

/// Forces from rapier vs native and brute force; returns the worst normalised
/// deviations `[deviation / tolerance (<= 1 passes), absolute]`.
fn agree_on(sys: &System) -> [f64; 2] {
    agree_on_with(sys, &ModelParams::default())
}

fn agree_on_with(sys: &System, model: &ModelParams) -> [f64; 2] {
    let breakdown = |sys: &System, det: &mut dyn Detector| breakdown_with(sys, det, model);
    let (bf, _) = breakdown(sys, &mut BruteForce::default());
    let (nat, _) = breakdown(sys, &mut VerletList::new(VerletList::DEFAULT_SKIN));
    let mut worst = compare(sys, &nat, &bf, "native vs brute force");
    for mode in modes() {
        let mut det = RapierDetector::new(sys, mode);
        let (rb, cand) = breakdown(sys, &mut det);
        assert!(missing_contacts(sys, &cand).is_empty(), "{mode:?}");
        worst = wmax(
            worst,
            compare(sys, &rb, &nat, &format!("{mode:?} vs native")),
        );
        worst = wmax(
            worst,
            compare(sys, &rb, &bf, &format!("{mode:?} vs brute force")),
        );
    }
    worst
}

#[test]
fn rapier_forces_agree_on_random_packings() {
    let mut worst = [0.0; 2];
    let mut touching = 0;
    for seed in 0..8 {
        let sys = random_system(seed, 300, 0.9, 0.3, Some(4.0 + seed as f64 * 0.3), false);
        // The packing must be a real test: many contacts of every kind.
        let (bf, _) = breakdown(&sys, &mut BruteForce::default());
        assert!(bf.energies.pair > 0.0 && bf.energies.cruiser > 0.0);
        touching += bf
            .body
            .iter()
            .filter(|f| f[0] != 0.0 || f[1] != 0.0)
            .count();
        worst = wmax(worst, agree_on(&sys));
    }
    assert!(touching > 20, "too few cruiser contacts: {touching}");
    println!(
        "random packings: worst deviation {:.3} of tolerance (1e-12 rel / 1e-14 abs), max |dF| {:e}",
        worst[0], worst[1]
    );
}

fn extreme_system(heading: [f64; 2]) -> System {
    let side = 30.0;
    let half = 0.5 * side;
    let r = 5.0;
    let c = Cruiser::new([1.0, -0.5], r, heading, Notch::default());
    let e = c.heading;
    let t = c.tangent();
    let at = |u: f64, w: f64| {
        [
            c.pos[0] + u * e[0] + w * t[0],
            c.pos[1] + u * e[1] + w * t[1],
        ]
    };
    let u0 = r - c.notch.depth;
    let u1 = c.side_wall_end();
    let hw = 0.5 * c.notch.width;
    let mut pos: Vec<([f64; 2], f64)> = vec![
        (at(-2.0, 0.3), 1.0),              // deep inside the body
        (c.pos, 1.4),                      // exactly at the centre
        (at(u0, hw), 1.0),                 // exactly at a notch bottom corner
        (at(u0, -hw), 1.4),                // the other bottom corner
        (at(u0 + 0.3, hw - 0.3), 1.0),     // in the channel, touching bottom and side
        (at(u0 + 0.2, -hw + 0.25), 1.4),   // same, other side
        (at(u0 + 0.4, 0.0), 1.0),          // on the channel axis, touching the bottom
        (at(u1, hw), 1.0),                 // on the mouth corner (segment end on the circle)
        (at(u1 + 0.2, hw - 0.05), 1.4),    // in the channel, outside the disc, near the mouth
        (at(u1 + 0.2, hw + 0.05), 1.0),    // just outside the channel, near the mouth
        (at(u0 + 1.0, hw), 1.0),           // exactly on a side wall (channel edge)
        (at(r + 0.45, 0.0), 1.0),          // in the mouth, touching nothing
        (at(-r - 0.5, 0.0), 1.0),          // exactly touching the rear of the body
        ([-half + 0.3, -half + 0.3], 1.0), // box corner
        ([half - 0.2, half - 0.6], 1.4),   // other corner
        ([-half - 0.1, 3.0], 1.0),         // centre past the left wall
        ([4.0, half], 1.4),                // centre exactly on the top wall
        ([5.0, 8.0], 1.0),                 // two coincident centres
        ([5.0, 8.0], 1.4),
        ([-6.0, 8.0], 1.0), // exactly touching pair
        ([-5.0, 8.0], 1.0),
    ];
    // A few random neighbours around the notch.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..30 {
        let u = rng.random_range(u0 - 1.0..r + 1.5);
        let w = rng.random_range(-2.5..2.5);
        pos.push((at(u, w), if rng.random::<bool>() { 1.0 } else { 1.4 }));
    }
    let mut p = Particles::default();
    for (k, (x, d)) in pos.into_iter().enumerate() {
        p.push(k as u64, d, d * d, x, [0.01 * k as f64, -0.02]);
    }
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: Some(c),
        time: 0.0,
    }
}

#[test]
fn rapier_forces_agree_on_extreme_configurations() {
    let mut worst = [0.0; 2];
    for heading in [[1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.6, 0.8]] {
        let sys = extreme_system(heading);
        worst = wmax(worst, agree_on(&sys));
        // The notch sub-shapes are reported with their compound index: particle 4
        // touches the bottom (sub-shape 1) and the +t side (sub-shape 2).
        let mut det = RapierDetector::new(&sys, RapierMode::EveryStep);
        breakdown(&sys, &mut det);
        let raw = det.raw_contacts();
        for part in [
            CruiserPart::Body,
            CruiserPart::NotchWall(0),
            CruiserPart::NotchWall(1),
        ] {
            assert!(
                raw.contains(&RapierContact::Cruiser { particle: 4, part }),
                "{heading:?}: particle 4 lacks {part:?}: {raw:?}"
            );
        }
        assert!(raw.contains(&RapierContact::Cruiser {
            particle: 5,
            part: CruiserPart::NotchWall(2)
        }));
        assert!(raw.contains(&RapierContact::Pair([17, 18])));
        // Sanity of the scene itself: the notch forces are really exercised.
        let (bf, _) = breakdown(&sys, &mut BruteForce::default());
        assert!(bf.notch[4] != [0.0; 2] && bf.notch[5] != [0.0; 2]);
        assert!(bf.body[1] != [0.0; 2] && bf.wall[13] != [0.0; 2]);
    }
    println!(
        "extreme configurations: worst deviation {:.3} of tolerance, max |dF| {:e}",
        worst[0], worst[1]
    );
}

#[test]
fn verification_check_can_fail() {
    // The brute-force checker used by the verification mode reports contacts that
    // are missing from a candidate list.
    let sys = extreme_system([1.0, 0.0]);
    let missing = missing_contacts(&sys, &Candidates::default());
    assert!(
        missing.iter().any(|m| m.starts_with("pair [17, 18]")),
        "{missing:?}"
    );
    assert!(missing.iter().any(|m| m.starts_with("cruiser 4")));
    assert!(missing.iter().any(|m| m.starts_with("wall 13")));
    let (_, cand) = breakdown(&sys, &mut BruteForce::default());
    assert!(missing_contacts(&sys, &cand).is_empty());
}

/// A dense packing (phi 0.86, carved around the cruiser) with random velocities,
/// gravity, and a cruiser pushed along its heading.
fn moving_scene(seed: u64, n: usize) -> System {
    let mut sys = random_system(seed, n, 0.86, 0.4, Some(4.0), true);
    let c = sys.cruiser.as_mut().unwrap();
    c.vel = [0.2 * c.heading[0], 0.2 * c.heading[1]];
    sys
}

/// Random placement leaves nearly coincident centres: the health check's default
/// runaway-overlap limit (0.5) would stop these unrelaxed scenes at once.
const RANDOM_PACKING_MAX_OVERLAP: f64 = 1.5;

#[test]
fn amortised_candidates_never_miss_a_contact() {
    let steps = 3000;
    for (seed, skin) in [(11, 0.3), (12, 0.1)] {
        let sys = moving_scene(seed, 400);
        let mut det = RapierDetector::new(&sys, RapierMode::Amortised { skin });
        let stats = det.enable_verification();
        let mut sim = Simulation::new(sys, ModelParams::default(), Box::new(det));
        sim.max_overlap = RANDOM_PACKING_MAX_OVERLAP;
        let c0 = sim.sys.cruiser.as_ref().unwrap().pos;
        sim.run(steps).unwrap();
        let c1 = sim.sys.cruiser.as_ref().unwrap().pos;
        let moved = (c1[0] - c0[0]).hypot(c1[1] - c0[1]);
        assert_eq!(stats.checks(), steps + 1);
        assert_eq!(
            stats.misses(),
            0,
            "skin {skin}: {:?}",
            stats.first_miss.lock().unwrap()
        );
        let det = sim.detections();
        // Amortisation must be real, and the scene must really move.
        assert!(det > 5 && det < steps / 2, "detections {det}");
        assert!(moved > 0.05, "cruiser moved only {moved}");
        println!(
            "skin {skin}: {det} detections in {steps} steps, cruiser moved {moved:.3}, 0 misses"
        );
    }
}

#[test]
fn particle_removal_rebuilds_the_world() {
    let mut sys = moving_scene(5, 300);
    let mut det = RapierDetector::new(&sys, RapierMode::Amortised { skin: 0.3 });
    let mut cand = Candidates::default();
    assert!(det.update(&sys, &mut cand));
    // Remove every third particle, as the protocol's insertion step does.
    sys.particles.retain(|i| i % 3 != 0);
    assert!(det.update(&sys, &mut cand));
    assert_eq!(det.world_builds(), 2);
    assert!(missing_contacts(&sys, &cand).is_empty());
    let ctx = LawContext::new(&ModelParams::default());
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(&sys, &cand, &ctx, &mut b);
    let (nat, _) = breakdown(&sys, &mut VerletList::new(0.3));
    compare(&sys, &b, &nat, "after removal");
    // A permutation of storage (same count) is caught too.
    let n = sys.particles.len();
    let order: Vec<usize> = (0..n).rev().collect();
    sys.particles.permute(&order);
    det.invalidate();
    assert!(det.update(&sys, &mut cand));
    assert_eq!(det.world_builds(), 3);
    assert!(missing_contacts(&sys, &cand).is_empty());
    // Positions moved by hand: invalidate forces a detection, without a rebuild.
    sys.particles.x[0] += 0.5;
    assert!(!det.update(&sys, &mut cand) || det.world_builds() == 3);
    det.invalidate();
    assert!(det.update(&sys, &mut cand));
    assert_eq!(det.world_builds(), 3);
    assert!(missing_contacts(&sys, &cand).is_empty());
}

#[test]
fn unmoved_bodies_are_still_detected() {
    // Detecting twice at identical positions (rapier skips pairs whose colliders did
    // not change) must give the same candidates.
    let sys = extreme_system([0.0, 1.0]);
    let mut det = RapierDetector::new(&sys, RapierMode::EveryStep);
    let mut a = Candidates::default();
    det.update(&sys, &mut a);
    let mut b = Candidates::default();
    det.update(&sys, &mut b);
    assert_eq!(det.detections(), 2);
    assert!(!a.pairs.is_empty() && !a.cruiser.is_empty() && !a.walls.is_empty());
    assert_eq!(a, b);
}

#[test]
fn names() {
    let sys = extreme_system([1.0, 0.0]);
    assert_eq!(
        RapierDetector::new(&sys, RapierMode::EveryStep).name(),
        "rapier-every-step"
    );
    assert_eq!(
        RapierDetector::new(&sys, RapierMode::default()).name(),
        "rapier-amortised"
    );
}

fn max_position_gap(a: &System, b: &System) -> f64 {
    let (p, q) = (&a.particles, &b.particles);
    assert_eq!(p.len(), q.len());
    let mut g: f64 = 0.0;
    for i in 0..p.len() {
        g = g.max((p.x[i] - q.x[i]).abs()).max((p.y[i] - q.y[i]).abs());
    }
    let (c, d) = (a.cruiser.as_ref().unwrap(), b.cruiser.as_ref().unwrap());
    g.max((c.pos[0] - d.pos[0]).abs())
        .max((c.pos[1] - d.pos[1]).abs())
}

/// A native Verlet list whose candidate lists are sorted after each rebuild: the
/// same summation order as the rapier detector (which sorts its lists).
struct SortedNative(VerletList);

impl Detector for SortedNative {
    fn update(&mut self, sys: &System, cand: &mut Candidates) -> bool {
        let rebuilt = self.0.update(sys, cand);
        if rebuilt {
            cand.pairs.sort_unstable();
            cand.walls.sort_unstable();
            cand.cruiser.sort_unstable();
        }
        rebuilt
    }
    fn invalidate(&mut self) {
        self.0.invalidate()
    }
    fn name(&self) -> String {
        "native-sorted".into()
    }
    fn detections(&self) -> u64 {
        self.0.detections()
    }
}

#[test]
fn trajectories_agree_with_native() {
    // Same scene, same shared force loop, same integrator: the only difference is the
    // order of the candidate lists (cell order for native, sorted for rapier), hence
    // the order of the force sums, so positions agree to rounding, amplified by the
    // dynamics over the run. With the native lists sorted the same way, the
    // trajectories are bit-identical.
    let steps = 10_000;
    let sys = moving_scene(21, 400);
    let model = ModelParams::default();
    let mut nat = Simulation::new(sys.clone(), model.clone(), Box::new(VerletList::new(0.3)));
    let mut ra = Simulation::new(
        sys.clone(),
        model.clone(),
        Box::new(RapierDetector::new(
            &sys,
            RapierMode::Amortised { skin: 0.3 },
        )),
    );
    let mut re = Simulation::new(
        sys.clone(),
        model.clone(),
        Box::new(RapierDetector::new(&sys, RapierMode::EveryStep)),
    );
    let mut ns = Simulation::new(
        sys.clone(),
        model,
        Box::new(SortedNative(VerletList::new(0.3))),
    );
    for s in [&mut nat, &mut ra, &mut re, &mut ns] {
        s.max_overlap = RANDOM_PACKING_MAX_OVERLAP;
    }
    let mut worst_a: f64 = 0.0;
    let mut worst_e: f64 = 0.0;
    for _ in 0..steps / 100 {
        nat.run(100).unwrap();
        ra.run(100).unwrap();
        re.run(100).unwrap();
        ns.run(100).unwrap();
        // Same summation order: bit-identical trajectories (the candidate supersets
        // differ, but a candidate that is not touching adds nothing).
        assert_eq!(
            ra.sys, ns.sys,
            "rapier-amortised vs sorted native at step {}",
            ra.steps
        );
        assert_eq!(
            re.sys, ns.sys,
            "rapier-every-step vs sorted native at step {}",
            re.steps
        );
        worst_a = worst_a.max(max_position_gap(&nat.sys, &ra.sys));
        worst_e = worst_e.max(max_position_gap(&nat.sys, &re.sys));
    }
    assert!(ra.detections() < re.detections() / 10);
    let c0 = sys.cruiser.as_ref().unwrap().pos;
    let c1 = nat.sys.cruiser.as_ref().unwrap().pos;
    println!(
        "{steps} steps: rapier (both modes) bit-identical to native with sorted candidates; max |dx| native (cell order) vs rapier-amortised {worst_a:e}, vs rapier-every-step {worst_e:e} (cruiser moved {:.3})",
        (c1[0] - c0[0]).hypot(c1[1] - c0[1])
    );
    assert!(worst_a < 1e-9 && worst_e < 1e-9);
}

/// A full preparation-settling plus one ejection relaxation of the small
/// horizontal scene with the amortised rapier detector checked against brute force
/// after every update: not one touching contact is ever missing. Heavy (O(N^2) per
/// step over ~1e5 steps): `cargo test --release --test rapier_agreement -- --ignored`.
#[test]
#[ignore = "heavy: a full relaxation with an O(N^2) check at every step"]
fn amortised_candidates_never_miss_over_a_full_horizontal_relaxation() {
    use cruiser::engine::detection::Backend;
    use cruiser::io::scenario::Scenario;
    use cruiser::protocol::{ejection, relax};
    let mut sc = Scenario::load(std::path::Path::new("scenarios/small-horizontal.toml")).unwrap();
    sc.backend = Backend::Native;
    let (mut sys, _) = cruiser::protocol::prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
    let n = ejection::shift_pocketed(&mut sys, 0.5).len();
    assert!(
        n > 0,
        "the prepared packing should have a pocketed particle"
    );
    let mut det = RapierDetector::new(
        &sys,
        RapierMode::Amortised {
            skin: RapierDetector::TUNED_SKIN,
        },
    );
    let stats = det.enable_verification();
    let mut sim = Simulation::new(sys, sc.model.clone(), Box::new(det));
    let rep = relax::relax(
        &mut sim,
        &cruiser::protocol::relax_settings(&sc),
        &mut |_, _| {},
    )
    .unwrap();
    println!(
        "{} steps ({} converged), {} checks, {} detections, {} misses",
        rep.steps,
        rep.converged,
        stats.checks(),
        sim.detections(),
        stats.misses()
    );
    assert!(stats.checks() as f64 >= rep.steps as f64);
    assert_eq!(stats.misses(), 0, "{:?}", stats.first_miss.lock().unwrap());
}

/// The options of the delta-ordering study (issue 15) change the law, not the
/// detection: both backends and brute force still agree to 1e-12, on random
/// packings and on the extreme configurations around the notch.
#[test]
fn rapier_forces_agree_under_every_notch_rule_and_body_stiffness() {
    use cruiser::model::params::{BodyStiffness, NotchRule};
    let mut worst = [0.0; 2];
    for (notch_rule, body_stiffness) in [
        (NotchRule::Continuous, BodyStiffness::PairMean),
        (NotchRule::Channel, BodyStiffness::Grain),
        (NotchRule::Continuous, BodyStiffness::Grain),
    ] {
        let model = ModelParams {
            notch_rule,
            body_stiffness,
            ..ModelParams::default()
        };
        for seed in 0..4 {
            let sys = random_system(seed, 300, 0.9, 0.3, Some(4.0 + seed as f64 * 0.3), false);
            worst = wmax(worst, agree_on_with(&sys, &model));
        }
        for h in [[1.0, 0.0], [0.0, -1.0], [0.6, 0.8]] {
            worst = wmax(worst, agree_on_with(&extreme_system(h), &model));
        }
    }
    println!(
        "options: worst deviation {:.3} of tolerance, max |dF| {:e}",
        worst[0], worst[1]
    );
}

/// Every indentation shape (issue 16): a V, a trapezoid, an undercut trapezoid,
/// a rounded pocket and an asymmetric polygon, on random packings and on discs
/// placed at every vertex, on every wall and about the mouth corners: rapier
/// (every mode) agrees with native and brute force to 1e-12 under both notch
/// rules, and a disc touching wall `k` is reported as sub-shape `k + 1`.
#[test]
fn rapier_forces_agree_on_every_indentation_shape() {
    use cruiser::model::indentation::Shape;
    use cruiser::model::params::NotchRule;
    let r = 5.0;
    let rim = |hw: f64| (r * r - hw * hw).sqrt();
    let shapes = [
        (
            Notch {
                width: 3.0,
                depth: 2.5,
            },
            Shape::V,
        ),
        (
            Notch {
                width: 3.0,
                depth: 2.0,
            },
            Shape::Trapezoid { bottom_width: 1.2 },
        ),
        (
            Notch {
                width: 2.0,
                depth: 2.0,
            },
            Shape::Trapezoid { bottom_width: 3.0 },
        ),
        (
            Notch {
                width: 3.0,
                depth: 2.2,
            },
            Shape::Rounded { segments: 12 },
        ),
        (
            Notch::default(),
            Shape::Polygon {
                vertices: vec![[rim(1.5), -1.5], [3.0, -0.4], [2.6, 1.0], [rim(1.0), 1.0]],
            },
        ),
    ];
    let mut worst = [0.0; 2];
    for (k, (notch, shape)) in shapes.iter().enumerate() {
        let shaped =
            |c: &Cruiser| Cruiser::with_shape(c.pos, c.radius, c.heading, *notch, shape).unwrap();
        for rule in [NotchRule::Channel, NotchRule::Continuous] {
            let model = ModelParams {
                notch_rule: rule,
                ..ModelParams::default()
            };
            for seed in 0..2 {
                let mut sys =
                    random_system(40 + seed + 2 * k as u64, 300, 0.9, 0.3, Some(r), false);
                let c = shaped(sys.cruiser.as_ref().unwrap());
                sys.cruiser = Some(c);
                worst = wmax(worst, agree_on_with(&sys, &model));
            }
            for heading in [[1.0, 0.0], [0.0, -1.0], [0.6, 0.8]] {
                let mut sys = extreme_system(heading);
                let c = shaped(sys.cruiser.as_ref().unwrap());
                // Discs on every vertex, on every wall's middle, just inside
                // each wall and about the mouth corners.
                let mut p = sys.particles.clone();
                let mut id = 1000;
                let segs = c.notch_segments();
                for (j, s) in segs.iter().enumerate() {
                    let m = [0.5 * (s.a[0] + s.b[0]), 0.5 * (s.a[1] + s.b[1])];
                    let d = if j.is_multiple_of(2) { 1.0 } else { 1.4 };
                    for q in [s.a, m, [m[0] + 0.3 * s.normal[0], m[1] + 0.3 * s.normal[1]]] {
                        p.push(id, d, d * d, q, [0.01, -0.02]);
                        id += 1;
                    }
                }
                let (m0, m1) = c.mouth();
                for m in [m0, m1] {
                    for (du, dw) in [(0.2, 0.05), (0.2, -0.05), (-0.1, 0.0)] {
                        p.push(id, 1.0, 1.0, c.world(m[0] + du, m[1] + dw), [0.0; 2]);
                        id += 1;
                    }
                }
                sys.particles = p;
                sys.cruiser = Some(c.clone());
                worst = wmax(worst, agree_on_with(&sys, &model));
                // Sub-shape bookkeeping: the disc just inside wall j touches it.
                let mut det = RapierDetector::new(&sys, RapierMode::EveryStep);
                breakdown_with(&sys, &mut det, &model);
                let raw = det.raw_contacts();
                let n0 = sys.particles.len() - 6 - 3 * segs.len();
                for j in 0..segs.len() {
                    let particle = (n0 + 3 * j + 2) as u32;
                    let part = CruiserPart::NotchWall(j as u8);
                    assert!(
                        raw.contains(&RapierContact::Cruiser { particle, part }),
                        "{shape:?}: particle {particle} lacks {part:?}"
                    );
                }
            }
        }
    }
    println!(
        "indentation shapes: worst deviation {:.3} of tolerance, max |dF| {:e}",
        worst[0], worst[1]
    );
}

/// A moving scene with a rounded cruiser (issue 16): the amortised rapier
/// detector never misses a contact and its trajectory is bit-identical to the
/// sorted native list's, as for the square.
#[test]
fn trajectories_agree_with_native_for_a_shaped_cruiser() {
    use cruiser::model::indentation::Shape;
    let mut sys = moving_scene(23, 400);
    let c = sys.cruiser.as_ref().unwrap();
    let mut shaped = Cruiser::with_shape(
        c.pos,
        c.radius,
        c.heading,
        Notch {
            width: 2.5,
            depth: 2.0,
        },
        &Shape::Rounded { segments: 10 },
    )
    .unwrap();
    shaped.vel = c.vel;
    sys.cruiser = Some(shaped);
    let model = ModelParams::default();
    let mut det = RapierDetector::new(&sys, RapierMode::Amortised { skin: 0.3 });
    let stats = det.enable_verification();
    let mut ra = Simulation::new(sys.clone(), model.clone(), Box::new(det));
    let mut ns = Simulation::new(sys, model, Box::new(SortedNative(VerletList::new(0.3))));
    for s in [&mut ra, &mut ns] {
        s.max_overlap = RANDOM_PACKING_MAX_OVERLAP;
    }
    for _ in 0..20 {
        ra.run(100).unwrap();
        ns.run(100).unwrap();
        assert_eq!(ra.sys, ns.sys, "at step {}", ra.steps);
    }
    assert_eq!(stats.misses(), 0, "{:?}", stats.first_miss.lock().unwrap());
}
