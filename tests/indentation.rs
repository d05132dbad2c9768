//! The cruiser's indentation of any shape (issue 16, part 2): every shape keeps
//! Newton's third law under both notch rules; the general polygon code on the
//! square is the rectangle's own code to round-off; a disc on a wall feels the
//! analytic wall law; the region and pocket are the polygon's interior plus the
//! mouth's strip, checked against independent geometry; the continuous rule stays
//! continuous and conservative on every shape (the channel rule's jumps are
//! exactly what the energy budget tallies); every pocket's shift lands in the rear
//! half; a shaped scene runs, resumes bit-identically and refuses bad shapes.
//! Backend agreement on every shape is in `tests/rapier_agreement.rs`.

use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::brute_force::BruteForce;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::forces::law_loop::{cruiser_energy, cruiser_force, cruiser_region};
use cruiser::engine::forces::{accumulate, Breakdown, LawContext};
use cruiser::engine::simulation::{Simulation, Tally};
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::indentation::{Indentation, Polygon, Shape};
use cruiser::model::params::{BodyStiffness, ModelParams, NotchRule};
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::walls::SimBox;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::Arc;

const R: f64 = 7.56;

/// Mouth corner `u` for a half width `hw`.
fn rim_u(hw: f64) -> f64 {
    (R * R - hw * hw).sqrt()
}

/// Every family, sizes off the paper's square (and an undercut trapezoid, a
/// half circle and an asymmetric free polygon), as `(name, notch, shape)`.
fn shapes() -> Vec<(&'static str, Notch, Shape)> {
    let n = |width: f64, depth: f64| Notch { width, depth };
    vec![
        ("square", Notch::default(), Shape::Rectangle),
        ("rectangle 3 x 1.5", n(3.0, 1.5), Shape::Rectangle),
        ("v 3 x 3", n(3.0, 3.0), Shape::V),
        (
            "trapezoid 3 / 1.5 x 2.5",
            n(3.0, 2.5),
            Shape::Trapezoid { bottom_width: 1.5 },
        ),
        (
            "undercut trapezoid 2 / 3.5 x 2.5",
            n(2.0, 2.5),
            Shape::Trapezoid { bottom_width: 3.5 },
        ),
        (
            "rounded 3 x 2.5",
            n(3.0, 2.5),
            Shape::Rounded { segments: 16 },
        ),
        (
            "half circle 3",
            n(3.0, R - rim_u(1.5) + 1.5),
            Shape::Rounded { segments: 24 },
        ),
        (
            "asymmetric polygon",
            Notch::default(),
            Shape::Polygon {
                vertices: vec![
                    [rim_u(1.5), -1.5],
                    [5.0, -0.5],
                    [4.5, 1.2],
                    [rim_u(1.0), 1.0],
                ],
            },
        ),
    ]
}

fn cruiser_at(pos: [f64; 2], heading: [f64; 2], notch: Notch, shape: &Shape) -> Cruiser {
    Cruiser::with_shape(pos, R, heading, notch, shape).unwrap()
}

fn model(rule: NotchRule, stiffness: BodyStiffness) -> ModelParams {
    ModelParams {
        notch_rule: rule,
        body_stiffness: stiffness,
        gravity: 0.0,
        ..ModelParams::default()
    }
}

/// Discs around and inside the indentation (overlaps allowed), random velocities.
fn crowd(seed: u64, c: &Cruiser) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Particles::default();
    let mut k = 0u64;
    let mut push = |p: &mut Particles, pos: [f64; 2], rng: &mut ChaCha8Rng| {
        let d = if k.is_multiple_of(2) { 1.0 } else { 1.4 };
        let vel = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
        p.push(k, d, d * d, pos, vel);
        k += 1;
    };
    // Around the whole disc, then many about the mouth and in the pocket.
    for _ in 0..200 {
        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let r = rng.random_range(R - 1.0..R + 1.0);
        push(&mut p, c.world(r * a.cos(), r * a.sin()), &mut rng);
    }
    for _ in 0..200 {
        let u = rng.random_range(R - 4.5..R + 1.2);
        let w = rng.random_range(-3.0..3.0);
        push(&mut p, c.world(u, w), &mut rng);
    }
    System {
        sim_box: SimBox::new(40.0),
        particles: p,
        cruiser: Some(c.clone()),
        time: 0.0,
    }
}

fn breakdown(sys: &System, m: &ModelParams) -> Breakdown {
    let mut cand = Candidates::default();
    BruteForce::default().update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &LawContext::new(m), &mut b);
    b
}

fn norm(f: [f64; 2]) -> f64 {
    f[0].hypot(f[1])
}

const RULES: [(NotchRule, BodyStiffness); 4] = [
    (NotchRule::Channel, BodyStiffness::PairMean),
    (NotchRule::Channel, BodyStiffness::Grain),
    (NotchRule::Continuous, BodyStiffness::PairMean),
    (NotchRule::Continuous, BodyStiffness::Grain),
];

#[test]
fn every_shape_keeps_newtons_third_law_under_every_rule() {
    for (name, notch, shape) in shapes() {
        let mut c = cruiser_at([0.5, -0.3], [0.6, 0.8], notch, &shape);
        c.vel = [0.01, -0.02];
        let sys = crowd(3, &c);
        for (rule, stiffness) in RULES {
            let b = breakdown(&sys, &model(rule, stiffness));
            // Particle-particle: the pair terms cancel; particle-cruiser (body and
            // every notch wall): the particles' sum is minus the cruiser's force.
            let (mut pair, mut cr, mut scale) = ([0.0; 2], [0.0; 2], 0.0);
            for i in 0..sys.particles.len() {
                for k in 0..2 {
                    pair[k] += b.pair[i][k];
                    cr[k] += b.body[i][k] + b.notch[i][k];
                }
                scale += norm(b.body[i]) + norm(b.notch[i]) + norm(b.pair[i]);
            }
            let fc = b.cruiser_force;
            let tol = 1e-13 * scale;
            assert!(norm(pair) < tol, "{name} {rule:?}: pair sum {pair:?}");
            assert!(
                norm([cr[0] + fc[0], cr[1] + fc[1]]) < tol,
                "{name} {rule:?} {stiffness:?}: particles {cr:?} vs cruiser {fc:?}"
            );
            // The walls really act, and on several grains.
            let walls = b.notch.iter().filter(|f| norm(**f) > 0.0).count();
            assert!(
                walls >= 5,
                "{name} {rule:?}: only {walls} grains on the walls"
            );
        }
    }
}

/// The square (and a trapezoid with equal bottom and mouth) built as a polygon.
fn square_as_polygons(pos: [f64; 2], heading: [f64; 2]) -> [Cruiser; 2] {
    let mut poly = Cruiser::new(pos, R, heading, Notch::default());
    poly.indentation = Indentation::Polygon(Arc::new(
        Polygon::new(R, 2.0, 2.0, &Shape::Rectangle).unwrap(),
    ));
    let trap = cruiser_at(
        pos,
        heading,
        Notch::default(),
        &Shape::Trapezoid { bottom_width: 2.0 },
    );
    [poly, trap]
}

#[test]
fn the_general_code_on_the_square_is_the_rectangle_code() {
    let (pos, heading) = ([0.5, -0.3], [0.6, 0.8]);
    let square = Cruiser::new(pos, R, heading, Notch::default());
    let sys = crowd(5, &square);
    for other in square_as_polygons(pos, heading) {
        assert_eq!(other.wall_count(), 3);
        let mut sys2 = sys.clone();
        sys2.cruiser = Some(other.clone());
        for (rule, stiffness) in RULES {
            let m = model(rule, stiffness);
            let (a, b) = (breakdown(&sys, &m), breakdown(&sys2, &m));
            let mut worst: f64 = 0.0;
            for i in 0..sys.particles.len() {
                for k in 0..2 {
                    for (x, y) in [(a.body[i][k], b.body[i][k]), (a.notch[i][k], b.notch[i][k])] {
                        let dev = (x - y).abs() / 1e-14f64.max(1e-12 * x.abs().max(y.abs()));
                        worst = worst.max(dev);
                    }
                }
            }
            assert!(worst <= 1.0, "{rule:?} {stiffness:?}: {worst} of tolerance");
            let (ea, eb) = (a.energies, b.energies);
            assert!((ea.notch - eb.notch).abs() <= 1e-12 * ea.notch.abs().max(1e-2));
            assert!((ea.cruiser - eb.cruiser).abs() <= 1e-12 * ea.cruiser.abs().max(1e-2));
        }
        // The same channel, pocket and body material (random points; a point on
        // a boundary line is never drawn).
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..100_000 {
            let q = square.world(rng.random_range(4.0..9.0), rng.random_range(-2.0..2.0));
            assert_eq!(square.in_channel(q), other.in_channel(q), "{q:?}");
            assert_eq!(square.in_pocket(q), other.in_pocket(q), "{q:?}");
            assert_eq!(square.in_body_material(q), other.in_body_material(q));
            let (ra, rb) = (square.rim_offset(q), other.rim_offset(q));
            assert!(
                norm([ra.0[0] - rb.0[0], ra.0[1] - rb.0[1]]) < 1e-13,
                "{q:?}"
            );
        }
    }
}

/// The cruiser's force on one disc at rest at world point `p`.
fn force_on(c: &Cruiser, rule: NotchRule, p: [f64; 2], d: f64) -> [f64; 2] {
    let ctx = LawContext::new(&model(rule, BodyStiffness::PairMean));
    cruiser_force(c, p, c.vel, d, &ctx, cruiser_region(c, p, rule))
}

/// Distance from `p` to the segment `a b` (written out independently).
fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[test]
fn a_disc_on_any_wall_feels_the_analytic_wall_law() {
    let (d, h) = (1.0, 0.3);
    // eps_W / d^2 (d - 2h), along the wall's inward normal, no damping at rest.
    let expected = 2.0 * (d - 2.0 * h);
    let mut single = 0;
    for (name, notch, shape) in shapes() {
        let c = cruiser_at([2.0, 1.0], [0.0, 1.0], notch, &shape);
        let segs = c.notch_segments();
        assert_eq!(segs.len(), c.wall_count());
        for (k, s) in segs.iter().enumerate() {
            let m = [0.5 * (s.a[0] + s.b[0]), 0.5 * (s.a[1] + s.b[1])];
            let p = [m[0] + h * s.normal[0], m[1] + h * s.normal[1]];
            assert!(
                c.in_channel(p),
                "{name}: wall {k}'s inner side is in the region"
            );
            for rule in [NotchRule::Channel, NotchRule::Continuous] {
                let f = force_on(&c, rule, p, d);
                // The walls within reach of this disc (a chain of segments at
                // smooth joints counts once), distances by independent geometry.
                let (mut near, mut chain_reached) = (0, false);
                for (j, q) in segs.iter().enumerate() {
                    chain_reached |= dist_to_segment(p, q.a, q.b) < 0.5 * d;
                    if !segs.joint(j) {
                        // The chain ends at segment j.
                        near += chain_reached as usize;
                        chain_reached = false;
                    }
                }
                let rim = c.rim_offset(p).0;
                if near == 1 && norm(rim) >= 0.5 * d {
                    let want = [expected * s.normal[0], expected * s.normal[1]];
                    assert!(
                        norm([f[0] - want[0], f[1] - want[1]]) < 1e-14,
                        "{name} wall {k} {rule:?}: {f:?} vs {want:?}"
                    );
                    single += 1;
                } else {
                    // Several walls (a short polyline wall, a corner): pushed
                    // inwards, off this wall.
                    assert!(
                        f[0] * s.normal[0] + f[1] * s.normal[1] > 0.0,
                        "{name} wall {k}"
                    );
                }
            }
        }
    }
    // Every wall of every shape but at the V's apex and the trapezoids' short
    // walls: a rounded pocket's polyline acts as one wall.
    assert!(single > 80, "{single} single-wall cases");
}

/// Inside the triangle `a b c` (barycentric signs), strictly.
fn in_triangle(p: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    let s = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (x, y, z) = (s(a, b, p), s(b, c, p), s(c, a, p));
    (x > 0.0 && y > 0.0 && z > 0.0) || (x < 0.0 && y < 0.0 && z < 0.0)
}

#[test]
fn region_and_pocket_are_the_polygon_plus_the_mouths_strip() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // V 3 x 3: the triangle (mouth corners, apex) and the strip |w| < 1.5 past
    // the mouth chord u = u1; the pocket stops at u = R.
    let c = cruiser_at(
        [0.0, 0.0],
        [1.0, 0.0],
        Notch {
            width: 3.0,
            depth: 3.0,
        },
        &Shape::V,
    );
    let (u1, u0) = (rim_u(1.5), R - 3.0);
    let (mut inside, mut strip) = (0, 0);
    for _ in 0..200_000 {
        let (u, w) = (rng.random_range(3.0..9.0), rng.random_range(-2.0..2.0));
        let tri = in_triangle([u, w], [u1, -1.5], [u0, 0.0], [u1, 1.5]);
        let str_ = u > u1 && w.abs() < 1.5;
        assert_eq!(c.in_channel([u, w]), tri || str_, "V at ({u}, {w})");
        assert_eq!(
            c.in_pocket([u, w]),
            tri || (str_ && u <= R),
            "V at ({u}, {w})"
        );
        inside += tri as usize;
        strip += str_ as usize;
    }
    assert!(inside > 5000 && strip > 5000);
    // Rounded: inside the half ellipse ((u1 - u) / a)^2 + (w / hw)^2 < 1 (less the
    // polyline's sagitta) is in, outside it and the strip is out.
    let c = cruiser_at(
        [0.0, 0.0],
        [1.0, 0.0],
        Notch {
            width: 3.0,
            depth: 2.5,
        },
        &Shape::Rounded { segments: 32 },
    );
    let a = u1 - (R - 2.5);
    for _ in 0..200_000 {
        let (u, w): (f64, f64) = (rng.random_range(4.0..8.0), rng.random_range(-2.0..2.0));
        let e = ((u1 - u) / a).powi(2) + (w / 1.5).powi(2);
        if u < u1 && e < 0.99 {
            assert!(c.in_channel([u, w]) && c.in_pocket([u, w]), "({u}, {w})");
        }
        if u < u1 && e > 1.0 {
            assert!(!c.in_channel([u, w]) && !c.in_pocket([u, w]), "({u}, {w})");
        }
    }
    // The undercut trapezoid: wider inside than at the mouth.
    let c = cruiser_at(
        [0.0, 0.0],
        [1.0, 0.0],
        Notch {
            width: 2.0,
            depth: 2.5,
        },
        &Shape::Trapezoid { bottom_width: 3.5 },
    );
    assert!(c.in_channel([R - 2.4, 1.7]) && !c.in_channel([R - 2.6, 1.0]));
    assert!(
        !c.in_channel([rim_u(1.0) + 0.1, 1.2]),
        "beside the mouth: body"
    );
}

#[test]
fn the_continuous_rule_is_continuous_and_conservative_on_every_shape() {
    let h = 1e-6;
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for (name, notch, shape) in shapes() {
        let c = cruiser_at([0.0, 0.0], [1.0, 0.0], notch, &shape);
        let ctx = LawContext::new(&model(NotchRule::Continuous, BodyStiffness::PairMean));
        let v = |p: [f64; 2], d: f64| {
            cruiser_energy(&c, p, d, &ctx, cruiser_region(&c, p, NotchRule::Continuous))
        };
        let segs = c.notch_segments();
        let mut checked = 0;
        while checked < 200 {
            let p = [rng.random_range(3.0..8.8), rng.random_range(-3.0..3.0)];
            let d = if rng.random::<bool>() { 1.0 } else { 1.4 };
            // Away from the walls themselves, where a centre passes through one.
            if segs.iter().any(|s| dist_to_segment(p, s.a, s.b) < 2e-3) {
                continue;
            }
            let f = force_on(&c, NotchRule::Continuous, p, d);
            let g = [
                (v([p[0] + h, p[1]], d) - v([p[0] - h, p[1]], d)) / (2.0 * h),
                (v([p[0], p[1] + h], d) - v([p[0], p[1] - h], d)) / (2.0 * h),
            ];
            assert!(
                (f[0] + g[0]).abs() < 1e-5 * (1.0 + norm(f))
                    && (f[1] + g[1]).abs() < 1e-5 * (1.0 + norm(f)),
                "{name} at {p:?} d {d}: F = {f:?}, -grad V = {:?}",
                [-g[0], -g[1]]
            );
            checked += 1;
        }
        // No jump across the strip's edges beside the mouth corners.
        let (m0, m1) = c.mouth();
        for (m, side) in [(m0, -1.0), (m1, 1.0)] {
            // Past the corner (at it, a centre crosses the wall's own line).
            for k in 0..10 {
                let u = m[0] + 0.02 + 0.05 * k as f64;
                let (a, b) = ([u, m[1] - side * 1e-9], [u, m[1] + side * 1e-9]);
                let (fa, fb) = (
                    force_on(&c, NotchRule::Continuous, a, 1.4),
                    force_on(&c, NotchRule::Continuous, b, 1.4),
                );
                assert!(
                    norm([fa[0] - fb[0], fa[1] - fb[1]]) < 1e-6,
                    "{name} at u = {u}"
                );
            }
        }
    }
}

/// A disc sliding past the `+t` mouth corner, across the strip's edge, every
/// dashpot off, the cruiser held: `(largest energy change, final change, tallied
/// partition energy)`.
fn corner_pass(rule: NotchRule, notch: Notch, shape: &Shape) -> (f64, f64, f64) {
    let mut c = cruiser_at([0.0, 0.0], [1.0, 0.0], notch, shape);
    c.fixed = true;
    let (_, m1) = c.mouth();
    let mut p = Particles::default();
    p.push(0, 1.4, 1.96, [m1[0] + 0.5, m1[1] - 0.7], [0.0, 0.3]);
    let sys = System {
        sim_box: SimBox::new(40.0),
        particles: p,
        cruiser: Some(c),
        time: 0.0,
    };
    let m = ModelParams {
        damping: 0.0,
        ..model(rule, BodyStiffness::PairMean)
    };
    let mut sim = Simulation::new(sys, m, Box::new(BruteForce::default()));
    sim.tally = Some(Tally::default());
    let e0 = sim.energies().total();
    let mut worst: f64 = 0.0;
    let mut crossed = false;
    for _ in 0..600 {
        sim.run(10).unwrap();
        worst = worst.max((sim.energies().total() - e0).abs());
        let c = sim.sys.cruiser.as_ref().unwrap();
        crossed |= c.frame([sim.sys.particles.x[0], sim.sys.particles.y[0]]).1 > m1[1];
    }
    assert!(crossed, "the disc must cross the strip's edge");
    let last = sim.energies().total() - e0;
    (worst, last, sim.tally.unwrap().partition)
}

#[test]
fn the_channel_rules_jump_is_the_tallied_partition_energy_on_every_shape() {
    for (name, notch, shape) in shapes() {
        let (cont, _, p_cont) = corner_pass(NotchRule::Continuous, notch, &shape);
        assert!(cont < 5e-6, "{name}: continuous rule drift {cont}");
        assert_eq!(p_cont, 0.0, "{name}: the continuous rule never changes law");
        let (chan, last, partition) = corner_pass(NotchRule::Channel, notch, &shape);
        assert!(
            chan > 100.0 * cont.max(1e-9),
            "{name}: channel drift {chan}"
        );
        // The energy the partition creates is what the budget tallies, up to the
        // integrator's first-order error of a step across the law's jump.
        println!("{name}: channel-rule energy change {last:e}, tallied {partition:e}, continuous drift {cont:e}");
        assert!(partition.abs() > 1e-3, "{name}: {partition}");
        assert!(
            (last - partition).abs() < 0.1 * partition.abs(),
            "{name}: energy change {last} vs tallied partition {partition}"
        );
    }
}

#[test]
fn every_pocket_shifts_into_the_rear_half() {
    use cruiser::protocol::ejection;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for (name, notch, shape) in shapes() {
        let e = [0.6, 0.8];
        let c = cruiser_at([1.0, -2.0], e, notch, &shape);
        let max = c.max_shift_delta();
        assert!(max > 2.0, "{name}: {max}");
        assert!(c.validate_shift("protocol.deltas", max).is_ok());
        let bad = c.validate_shift("protocol.deltas", max + 1e-6).unwrap_err();
        assert!(bad.to_string().contains("rear half"), "{bad}");
        assert!(c.validate_shift("protocol.deltas", -0.1).is_err());
        for delta in [0.0, 0.5, max] {
            let mut p = Particles::default();
            let mut k = 0;
            while p.len() < 300 {
                let q = c.world(
                    rng.random_range(R - 5.0..R + 0.5),
                    rng.random_range(-2.0..2.0),
                );
                p.push(k, 1.0, 1.0, q, [0.0; 2]);
                k += 1;
            }
            let mut sys = System {
                sim_box: SimBox::new(60.0),
                particles: p,
                cruiser: Some(c.clone()),
                time: 0.0,
            };
            let before = sys.clone();
            let pocketed = ejection::pocketed(&sys);
            assert!(pocketed.len() > 20, "{name}");
            let ids = ejection::shift_pocketed(&mut sys, delta);
            assert_eq!(ids.len(), pocketed.len());
            let s = R + delta;
            let cr = sys.cruiser.as_ref().unwrap();
            for i in 0..sys.particles.len() {
                let (x0, y0) = (before.particles.x[i], before.particles.y[i]);
                let (x, y) = (sys.particles.x[i], sys.particles.y[i]);
                if pocketed.contains(&i) {
                    assert!((x - (x0 - s * cr.heading[0])).abs() < 1e-12);
                    assert!((y - (y0 - s * cr.heading[1])).abs() < 1e-12);
                    let (u, w) = cr.frame([x, y]);
                    assert!(
                        u <= -delta + 1e-12 && u.hypot(w) <= R + 1e-12,
                        "{name}: ({u}, {w})"
                    );
                } else {
                    assert_eq!((x, y), (x0, y0));
                }
            }
        }
    }
}

/// A small horizontal scene with the indentation `extra` (TOML lines of `[cruiser]`).
fn shaped_scene(extra: &str) -> cruiser::io::scenario::Scenario {
    let base = std::fs::read_to_string("scenarios/small-horizontal.toml").unwrap();
    let text = base.replace("[cruiser]\n", &format!("[cruiser]\n{extra}\n"));
    cruiser::io::scenario::Scenario::parse(&text, Path::new("shaped.toml")).unwrap()
}

#[test]
fn scenario_keys_build_every_shape() {
    let sc = shaped_scene("notch_shape = \"v\"\nnotch_width = 3.0\nnotch_depth = 2.5");
    let c = sc.cruiser.build(sc.packing.box_side());
    assert_eq!(c.shape(), Shape::V);
    assert_eq!(c.wall_count(), 2);
    let sc = shaped_scene("notch_shape = \"trapezoid\"\nnotch_bottom_width = 1.0");
    assert_eq!(
        sc.cruiser.build(30.0).shape(),
        Shape::Trapezoid { bottom_width: 1.0 }
    );
    let sc = shaped_scene("notch_shape = \"rounded\"");
    assert_eq!(sc.cruiser.build(30.0).wall_count(), 16);
    let sc = shaped_scene("notch_shape = \"rounded\"\nnotch_arc_segments = 40");
    assert_eq!(sc.cruiser.build(30.0).wall_count(), 40);
    // The effective scenario (scenario.toml of a run) reads back equal; the
    // default writes no new key.
    for sc in [
        shaped_scene("notch_shape = \"trapezoid\"\nnotch_bottom_width = 1.0"),
        shaped_scene("notch_shape = \"rounded\"\nnotch_arc_segments = 40"),
    ] {
        let text = toml::to_string(&sc).unwrap();
        let back = cruiser::io::scenario::Scenario::parse(&text, Path::new("x")).unwrap();
        assert_eq!(back, sc);
    }
    let text = toml::to_string(&shaped_scene("")).unwrap();
    assert!(!text.contains("notch_shape") && !text.contains("notch_vertices"));
    // A polygon in the small scene's cruiser (R = 0.22 L).
    let sc = shaped_scene("");
    let r = sc.cruiser.radius_fraction * sc.packing.box_side();
    let (a, b) = ((r * r - 1.0f64).sqrt(), (r * r - 2.25f64).sqrt());
    let sc = shaped_scene(&format!(
        "notch_shape = \"polygon\"\nnotch_vertices = [[{a}, -1.0], [{}, 0.0], [{b}, 1.5]]",
        r - 2.0
    ));
    let c = sc.cruiser.build(sc.packing.box_side());
    assert_eq!(c.wall_count(), 2);
    assert!((c.notch.width - 2.5).abs() < 1e-12 && (c.notch.depth - 2.0).abs() < 1e-12);
}

#[test]
fn a_shaped_scene_runs_and_resumes_bit_identically() {
    use cruiser::protocol::campaign::{run_campaign, CampaignOptions};
    let mut sc = shaped_scene("notch_shape = \"v\"\nnotch_width = 3.0\nnotch_depth = 2.5");
    sc.name = "shaped".into();
    sc.protocol.configurations = 1;
    sc.protocol.deltas = vec![2.0];
    sc.protocol.ejections = 2;
    sc.protocol.check_interval = 50.0;
    sc.validate().unwrap();
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("indentation-resume");
    let _ = std::fs::remove_dir_all(&root);
    let opt = |out: &Path| CampaignOptions {
        out: out.to_path_buf(),
        threads: 2,
        shard: None,
        progress: false,
    };
    let out = root.join("run");
    let full = run_campaign(&sc, &opt(&out)).unwrap();
    assert_eq!(full.rows.len(), 2);
    assert!(full.failures.is_empty(), "{:?}", full.failures);
    let run = cruiser::protocol::layout::run_dir(&out, 0, 2.0);
    let state = std::fs::read_to_string(run.join("state_002.csv")).unwrap();
    assert!(
        state.contains("# notch_shape = v"),
        "the state carries the shape"
    );
    // One ejection first, then extended to two: the second resumes from
    // state_001.csv, which must carry the V, and gives the same bits.
    let part = root.join("resumed");
    sc.protocol.ejections = 1;
    assert_eq!(run_campaign(&sc, &opt(&part)).unwrap().rows.len(), 1);
    sc.protocol.ejections = 2;
    let again = run_campaign(&sc, &opt(&part)).unwrap();
    assert_eq!(again.rows, full.rows);
    let run2 = cruiser::protocol::layout::run_dir(&part, 0, 2.0);
    for f in [
        "ejection_002.csv",
        "series_002.csv",
        "energy_002.csv",
        "state_002.csv",
    ] {
        assert_eq!(
            std::fs::read(run.join(f)).unwrap(),
            std::fs::read(run2.join(f)).unwrap(),
            "{f}"
        );
    }
    assert!(
        full.rows.iter().any(|r| r.ejected > 0),
        "grains were ejected"
    );
}

#[test]
fn the_sweep_scenes_load_and_the_square_is_the_paper_scene() {
    use cruiser::io::scenario::Scenario;
    let list = std::fs::read_to_string("validation/geometry/geometries.csv").unwrap();
    let names: Vec<&str> = list
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert!(names.len() >= 12 && names[0] == "rect_w2_d2");
    let mut families = std::collections::BTreeSet::new();
    for name in &names {
        let p = format!("validation/geometry/scenes/{name}.toml");
        let sc = Scenario::load(Path::new(&p)).unwrap_or_else(|e| panic!("{p}: {e}"));
        assert_eq!(sc.protocol.deltas, vec![0.5, 2.0], "{p}");
        assert_eq!(
            (sc.protocol.configurations, sc.protocol.ejections),
            (10, 20)
        );
        let c = sc.cruiser.build(sc.packing.box_side());
        assert!(c.max_shift_delta() >= 2.0, "{p}");
        families.insert(sc.cruiser.notch_shape.name());
    }
    assert_eq!(families.len(), 4, "{families:?}");
    // The square's scene is MODEL.md's horizontal scene, but for the deltas and run counts.
    let mut sq = Scenario::load(Path::new("validation/geometry/scenes/rect_w2_d2.toml")).unwrap();
    let mut h = Scenario::load(Path::new("scenarios/horizontal.toml")).unwrap();
    for s in [&mut sq, &mut h] {
        s.name.clear();
        s.description.clear();
        s.protocol = Default::default();
    }
    assert_eq!(sq, h);
}
