//! The notch rules and body stiffnesses of `model.notch_rule` and
//! `model.body_stiffness`: MODEL.md's channel partition jumps where a centre
//! crosses a channel edge beside the mouth; the continuous rule does not, is the
//! gradient of its potential, conserves energy without damping, keeps Newton's
//! third law, and is MODEL.md's body law away from the notch.

use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::brute_force::BruteForce;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::detection::native::VerletList;
use cruiser::engine::forces::law_loop::{
    cruiser_energy, cruiser_force, cruiser_particle, cruiser_region,
};
use cruiser::engine::forces::{accumulate, Breakdown, ForceSink, LawContext};
use cruiser::engine::simulation::Simulation;
use cruiser::model::contact_laws::LawOut;
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::params::{BodyStiffness, ModelParams, NotchRule};
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::walls::SimBox;
use rand::{Rng, SeedableRng};

const R: f64 = 7.56;

fn model(rule: NotchRule, stiffness: BodyStiffness) -> ModelParams {
    ModelParams {
        notch_rule: rule,
        body_stiffness: stiffness,
        gravity: 0.0,
        ..ModelParams::default()
    }
}

fn cruiser() -> Cruiser {
    Cruiser::new([0.0, 0.0], R, [1.0, 0.0], Notch::default())
}

/// The force of the cruiser on one resting disc of diameter `d` at `(u, w)` (the
/// cruiser heads +x from the origin, so `(u, w) = (x, y)`).
fn force(rule: NotchRule, d: f64, u: f64, w: f64) -> [f64; 2] {
    let c = cruiser();
    let ctx = LawContext::new(&model(rule, BodyStiffness::PairMean));
    let region = cruiser_region(&c, [u, w], rule);
    cruiser_force(&c, [u, w], [0.0; 2], d, &ctx, region)
}

fn norm(f: [f64; 2]) -> f64 {
    f[0].hypot(f[1])
}

#[test]
fn the_channel_rule_jumps_at_the_mouth_and_the_continuous_rule_does_not() {
    let eps = 1e-9;
    let mut worst_jump_channel: f64 = 0.0;
    for d in [1.0, 1.4] {
        for k in 0..13 {
            // Beside the mouth corner, outside the body: u past the wall's end.
            let u = 7.5 + 0.05 * k as f64;
            for side in [1.0, -1.0] {
                let w = side * 1.0;
                let inside = force(NotchRule::Continuous, d, u, w - side * eps);
                let outside = force(NotchRule::Continuous, d, u, w + side * eps);
                let jump = norm([inside[0] - outside[0], inside[1] - outside[1]]);
                assert!(
                    jump < 1e-6,
                    "continuous rule jumps by {jump} at u = {u}, d = {d}"
                );
                let a = force(NotchRule::Channel, d, u, w - side * eps);
                let b = force(NotchRule::Channel, d, u, w + side * eps);
                if norm(a) > 1e-3 {
                    worst_jump_channel = worst_jump_channel.max(norm(a) / norm(b).max(1e-12));
                }
            }
        }
    }
    // MODEL.md's partition: two orders of magnitude between the sides (the
    // stability report quotes 137x at u = 7.9).
    assert!(worst_jump_channel > 100.0, "{worst_jump_channel}");
    // Across the rim away from the notch the two rules are the same law.
    for (u, w) in [(-7.56, 0.3), (2.0, 7.3), (5.0, -5.3)] {
        for d in [1.0, 1.4] {
            let (a, b) = (
                force(NotchRule::Channel, d, u, w),
                force(NotchRule::Continuous, d, u, w),
            );
            assert!(
                norm([a[0] - b[0], a[1] - b[1]]) < 1e-14 * (1.0 + norm(a)),
                "{a:?} {b:?}"
            );
        }
    }
}

#[test]
fn the_continuous_rule_is_the_gradient_of_its_potential() {
    let c = cruiser();
    let ctx = LawContext::new(&model(NotchRule::Continuous, BodyStiffness::PairMean));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let v = |p: [f64; 2], d: f64| {
        cruiser_energy(&c, p, d, &ctx, cruiser_region(&c, p, NotchRule::Continuous))
    };
    let h = 1e-6;
    let mut checked = 0;
    while checked < 300 {
        let p = [rng.random_range(4.0..8.8), rng.random_range(-2.5..2.5)];
        let d = if rng.random::<bool>() { 1.0 } else { 1.4 };
        // Stay away from the walls' own lines, where a centre would pass through one.
        let (u, w): (f64, f64) = (p[0], p[1]);
        let near_wall =
            ((w.abs() - 1.0).abs() < 2e-3 && u < 7.5) || ((u - 5.56).abs() < 2e-3 && w.abs() < 1.0);
        if near_wall {
            continue;
        }
        let f = force(NotchRule::Continuous, d, u, w);
        let g = [
            (v([u + h, w], d) - v([u - h, w], d)) / (2.0 * h),
            (v([u, w + h], d) - v([u, w - h], d)) / (2.0 * h),
        ];
        assert!(
            (f[0] + g[0]).abs() < 1e-5 * (1.0 + norm(f))
                && (f[1] + g[1]).abs() < 1e-5 * (1.0 + norm(f)),
            "at ({u}, {w}) d {d}: F = {f:?}, -grad V = {:?}",
            [-g[0], -g[1]]
        );
        checked += 1;
    }
}

/// A disc sliding past the mouth corner, across the channel edge, with every
/// dashpot off and the cruiser held: returns the largest change of the total
/// energy over the pass.
fn energy_drift(rule: NotchRule) -> f64 {
    let mut c = cruiser();
    c.fixed = true;
    let mut p = Particles::default();
    // In front of the mouth, in the channel, moving across the channel edge while
    // it touches the corner (7.49, 1).
    p.push(0, 1.4, 1.96, [8.0, 0.3], [0.0, 0.3]);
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
    let e0 = sim.energies().total();
    let mut worst: f64 = 0.0;
    let mut crossed = false;
    for _ in 0..600 {
        sim.run(10).unwrap();
        worst = worst.max((sim.energies().total() - e0).abs());
        let c = sim.sys.cruiser.as_ref().unwrap();
        let (_, w) = c.frame([sim.sys.particles.x[0], sim.sys.particles.y[0]]);
        crossed |= w > 1.0;
    }
    assert!(crossed, "the disc must cross the channel edge");
    worst
}

#[test]
fn the_continuous_rule_conserves_energy_past_the_corner_and_the_channel_rule_does_not() {
    let (cont, chan) = (
        energy_drift(NotchRule::Continuous),
        energy_drift(NotchRule::Channel),
    );
    println!("energy drift past the mouth corner: continuous {cont:e}, channel {chan:e}");
    assert!(cont < 5e-6, "continuous rule drift {cont}");
    assert!(chan > 100.0 * cont.max(1e-9), "channel rule drift {chan}");
}

#[test]
fn every_rule_keeps_newtons_third_law_and_the_default_loop_is_the_general_one() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut p = Particles::default();
    for k in 0..400u64 {
        let d = if k % 2 == 0 { 1.0 } else { 1.4 };
        let pos = [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)];
        let vel = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
        p.push(k, d, d * d, pos, vel);
    }
    let mut c = Cruiser::new([0.5, -0.3], R, [0.6, 0.8], Notch::default());
    c.vel = [0.01, -0.02];
    let sys = System {
        sim_box: SimBox::new(24.0),
        particles: p,
        cruiser: Some(c),
        time: 0.0,
    };
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(&sys, &mut cand);
    for rule in [NotchRule::Channel, NotchRule::Continuous] {
        for stiffness in [BodyStiffness::PairMean, BodyStiffness::Grain] {
            let ctx = LawContext::new(&model(rule, stiffness));
            let mut b = Breakdown::new(sys.particles.len());
            accumulate(&sys, &cand, &ctx, &mut b);
            let mut sum = [0.0; 2];
            for (fb, fnotch) in b.body.iter().zip(&b.notch) {
                sum[0] += fb[0] + fnotch[0];
                sum[1] += fb[1] + fnotch[1];
            }
            let fc = b.cruiser_force;
            assert!(
                (sum[0] + fc[0]).abs() < 1e-12 && (sum[1] + fc[1]).abs() < 1e-12,
                "{rule:?} {stiffness:?}: {sum:?} vs {fc:?}"
            );
            assert!(norm(fc) > 0.0, "the cruiser must be touched");
        }
    }
    // The written-out default loop and the general one (through cruiser_particle)
    // give the same bits.
    let ctx = LawContext::new(&model(NotchRule::Channel, BodyStiffness::PairMean));
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(&sys, &cand, &ctx, &mut b);
    let c = sys.cruiser.as_ref().unwrap();
    let segs = c.notch_segments();
    for &i in &cand.cruiser {
        let i = i as usize;
        let mut one = Breakdown::new(sys.particles.len());
        let pp = &sys.particles;
        let pos = [pp.x[i], pp.y[i]];
        let region = cruiser_region(c, pos, NotchRule::Channel);
        cruiser_particle(
            c,
            &segs,
            i,
            pos,
            [pp.vx[i], pp.vy[i]],
            pp.d[i],
            &ctx,
            region,
            &mut one,
        );
        for k in 0..2 {
            assert_eq!(one.body[i][k].to_bits(), b.body[i][k].to_bits());
            assert_eq!(one.notch[i][k].to_bits(), b.notch[i][k].to_bits());
        }
    }
}

#[test]
fn the_grain_stiffness_is_the_grains_own_scale() {
    for d in [1.0, 1.4] {
        // A disc 2 d_s deep behind the centre: overlap d_iC - r.
        let (u, w) = (-(R + 0.5 * d - 2.0), 0.0);
        let soft = force(NotchRule::Channel, d, u, w);
        let ctx_grain = model(NotchRule::Channel, BodyStiffness::Grain);
        let c = cruiser();
        let ctx = LawContext::new(&ctx_grain);
        struct F(f64);
        impl ForceSink for F {
            const ENERGY: bool = true;
            fn pair(&mut self, _: usize, _: usize, _: &LawOut) {}
            fn wall(&mut self, _: usize, _: &LawOut) {}
            fn body(&mut self, _: usize, o: &LawOut) {
                self.0 += o.f[0];
            }
            fn notch(&mut self, _: usize, _: &LawOut) {}
            fn gravity(&mut self, _: usize, _: &LawOut) {}
            fn cruiser_gravity(&mut self, _: &LawOut) {}
        }
        let mut f = F(0.0);
        cruiser_particle(
            &c,
            &c.notch_segments(),
            0,
            [u, w],
            [0.0; 2],
            d,
            &ctx,
            false,
            &mut f,
        );
        let dic = R + 0.5 * d;
        assert!((soft[0] + 2.0 / (dic * dic)).abs() < 1e-14, "{soft:?}");
        assert!((f.0 + 2.0 / (d * d)).abs() < 1e-14, "{}", f.0);
    }
}
