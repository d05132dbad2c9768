//! The cruiser's notch: overdamped notch walls, the channel rule, Newton's third law.
//!
//! Analytic expectations:
//! - a notch wall is the image-disc law (stiffness `2 eps_W / d^2` in the
//!   centre-to-wall distance) plus a dashpot `b_C = 50 b = 25`; against a fixed
//!   cruiser the particle's own mass `m = d^2` oscillates, so
//!   `zeta = b_C / (2 sqrt(2 eps_W m / d^2)) = 25 / 4 = 6.25` for both sizes:
//!   overdamped, the overlap decays without ever crossing zero (no rebound);
//!   with `b_C = 0.5` (`zeta = 1/8`) it rebounds with `e = exp(-pi zeta/sqrt(1-zeta^2))`;
//! - MODEL.md's channel rule: a centre with `|w| < width/2` and `u > R - depth` feels
//!   the notch walls only, any other centre the body only;
//! - every contact force on a particle acts on the cruiser with the opposite sign,
//!   so the total force is gravity plus the box walls.

mod common;

use common::{model, paper_cruiser, rel_err, simulation, system, Disc};
use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::brute_force::BruteForce;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::forces::{accumulate, Breakdown, LawContext};
use cruiser::model::contact_laws;
use cruiser::model::cruiser::Cruiser;
use cruiser::model::params::ModelParams;
use cruiser::model::system::System;
use cruiser::model::units::{disc_mass, D_LARGE, D_SMALL, EPS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SIDE: f64 = 60.0;
const R: f64 = 7.56;
const DEPTH: f64 = 2.0;
const HALF_WIDTH: f64 = 1.0;
const EPS_W: f64 = 2.0 * EPS;

/// World point of cruiser-frame `(u, w)` for a cruiser at the origin.
fn world(c: &Cruiser, u: f64, w: f64) -> [f64; 2] {
    let (e, t) = (c.heading, c.tangent());
    [u * e[0] + w * t[0], u * e[1] + w * t[1]]
}

/// Push a disc at `v0` into the notch bottom of a fixed cruiser (heading `e`,
/// g = 0). Returns (overlap went back to zero after contact, outward speed along
/// `e` at that moment, max overlap, cruiser moved). `phase` in [0, 1) shifts the
/// first contact within a step.
fn push_into_bottom(
    d: f64,
    heading: [f64; 2],
    notch_ratio: f64,
    phase: f64,
) -> (bool, f64, f64, bool) {
    let mut c = paper_cruiser([0.0, 0.0], heading);
    c.fixed = true;
    let v0 = 0.1;
    let u0 = R - DEPTH + 0.5 * d + 0.05 + phase * v0 * 0.01;
    let pos = world(&c, u0, 0.0);
    let vel = [-v0 * c.heading[0], -v0 * c.heading[1]];
    let sys = system(SIDE, &[Disc::new(d, pos, vel)], Some(c.clone()));
    let m = ModelParams {
        notch_damping_ratio: notch_ratio,
        ..model(0.5, 0.0, 0.01)
    };
    let mut sim = simulation(sys, m);
    let mut touched = false;
    let mut max_overlap: f64 = 0.0;
    for _ in 0..10_000 {
        sim.step();
        let p = &sim.sys.particles;
        let cr = sim.sys.cruiser.as_ref().unwrap();
        let (u, w) = cr.frame([p.x[0], p.y[0]]);
        assert!(
            cr.in_channel([p.x[0], p.y[0]]),
            "left the channel: u {u} w {w}"
        );
        let overlap = d - 2.0 * (u - (R - DEPTH));
        max_overlap = max_overlap.max(overlap);
        if overlap > 0.0 {
            touched = true;
        } else if touched {
            let vu = p.vx[0] * cr.heading[0] + p.vy[0] * cr.heading[1];
            return (true, vu, max_overlap, cr.pos != c.pos);
        }
    }
    assert!(touched, "never reached the notch bottom");
    let cr = sim.sys.cruiser.as_ref().unwrap();
    (false, 0.0, max_overlap, cr.pos != c.pos)
}

/// Analytic peak overlap `2 x_max` of the overdamped notch-bottom contact, for
/// `m x'' = -b_C x' - k x`, `x(0) = 0`, `x'(0) = v0`, `k = 2 eps_W / d^2`:
/// roots `s_1,2 = (-b_C +- sqrt(b_C^2 - 4 k m)) / (2m)`,
/// `x(t) = v0 (e^{s1 t} - e^{s2 t}) / (s1 - s2)`, peak at `t* = ln(s2/s1) / (s1 - s2)`.
fn overdamped_peak_overlap(d: f64, v0: f64) -> f64 {
    let (m, k, b) = (disc_mass(d), 2.0 * EPS_W / (d * d), 25.0);
    let disc = (b * b - 4.0 * k * m).sqrt();
    let (s1, s2) = ((-b + disc) / (2.0 * m), (-b - disc) / (2.0 * m));
    let t = (s2 / s1).ln() / (s1 - s2);
    2.0 * v0 * ((s1 * t).exp() - (s2 * t).exp()) / (s1 - s2)
}

/// No rebound from the overdamped notch bottom (`b_C = 25`, `zeta = 6.25`): once
/// in contact, the overlap never returns to zero in 100 time units (the slow root
/// `|s1| ~ k / b_C = 0.16` would take ~ 10^3 time units to decay the overlap to
/// round-off), for three headings, both sizes and 8 entry phases.
///
/// The peak overlap is printed against the continuous solution. It depends strongly
/// on the entry phase at dt = 0.01: in the first step of contact the dashpot already
/// removes `b_C dt / m = 25 %` of a small disc's momentum, however small the overlap,
/// so the peak is only checked within that fraction.
#[test]
fn notch_bottom_is_overdamped_no_rebound() {
    for d in [D_SMALL, D_LARGE] {
        let peak_th = overdamped_peak_overlap(d, 0.1);
        let (mut lo, mut hi) = (f64::MAX, 0.0f64);
        for heading in [[1.0, 0.0], [0.0, -1.0], [0.6, 0.8]] {
            for k in 0..8 {
                let (separated, vu, peak, moved) =
                    push_into_bottom(d, heading, 50.0, k as f64 / 8.0);
                assert!(!moved, "fixed cruiser moved");
                assert!(peak > 0.0);
                assert!(
                    !separated,
                    "d = {d}, e = {heading:?}: particle left the notch bottom with outward speed {vu}"
                );
                lo = lo.min(peak);
                hi = hi.max(peak);
            }
        }
        let bound = 25.0 * 0.01 / disc_mass(d);
        println!(
            "b_C = 25, d = {d}: no separation; peak overlap over phases [{lo:.4e}, {hi:.4e}], \
             continuous solution {peak_th:.4e} (rel. range [{:+.3}, {:+.3}], first-step dashpot fraction {bound:.3})",
            lo / peak_th - 1.0,
            hi / peak_th - 1.0,
        );
        assert!(hi <= peak_th * 1.01 && lo >= peak_th * (1.0 - 1.05 * bound));
    }
}

/// Control for the test above: with `b_C = b` the same push rebounds, with the
/// underdamped restitution of the notch-wall oscillator (1 % at dt = 0.01, the
/// first-order dashpot error bound `b_C dt / m` of tests/restitution.rs).
#[test]
fn notch_bottom_with_weak_damping_rebounds_with_oscillator_restitution() {
    for d in [D_SMALL, D_LARGE] {
        let (separated, vu, _, _) = push_into_bottom(d, [1.0, 0.0], 1.0, 0.5);
        let (m, k, bc) = (disc_mass(d), 2.0 * EPS_W / (d * d), 0.5);
        let zeta = bc / (2.0 * (k * m).sqrt());
        let e_th = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        let e = vu / 0.1;
        println!("b_C = 0.5, d = {d}: rebound e = {e:.5}, analytic {e_th:.5}");
        assert!(separated && vu > 0.0);
        assert!(rel_err(e, e_th) < 1e-2, "e = {e}, analytic {e_th}");
    }
}

/// Force on one particle at `(u, w)` (velocity `vel`) from a fixed cruiser with
/// heading `e`, as the simulation computes it, with the cruiser's reaction.
fn force_at(
    heading: [f64; 2],
    d: f64,
    u: f64,
    w: f64,
    vel: [f64; 2],
) -> ([f64; 2], [f64; 2], Cruiser) {
    let mut c = paper_cruiser([0.0, 0.0], heading);
    c.fixed = true;
    let pos = world(&c, u, w);
    let sys = system(SIDE, &[Disc::new(d, pos, vel)], Some(c));
    let sim = simulation(sys, model(0.5, 0.0, 0.01));
    let p = &sim.sys.particles;
    let cr = sim.sys.cruiser.clone().unwrap();
    ([p.fx[0], p.fy[0]], cr.force, cr)
}

fn notch_law(c: &Cruiser, pos: [f64; 2], vel: [f64; 2], d: f64) -> [f64; 2] {
    let mut f = [0.0; 2];
    for s in c.notch_segments() {
        let o = contact_laws::notch_wall(s.offset_to(pos), s.normal, vel, d, EPS_W, 25.0, 0.25);
        f[0] += o.f[0];
        f[1] += o.f[1];
    }
    f
}

fn body_law(c: &Cruiser, pos: [f64; 2], d: f64) -> [f64; 2] {
    contact_laws::cruiser_body(pos, d, c.radius, c.heading, EPS).f
}

fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    let scale = 1.0 + b[0].abs().max(b[1].abs());
    (a[0] - b[0]).abs() < 1e-13 * scale && (a[1] - b[1]).abs() < 1e-13 * scale
}

#[test]
fn channel_rule_switches_law_exactly_at_channel_edge() {
    // Heading +x and -y with the cruiser at the origin: the frame is exact in f64.
    let vel = [0.03, -0.02];
    for heading in [[1.0, 0.0], [0.0, -1.0]] {
        for d in [D_SMALL, D_LARGE] {
            // Side edge, |w| = width/2, at u = R - 0.5 (inside the pocket depth).
            let u = R - 0.5;
            for sign in [1.0, -1.0] {
                let w_in = sign * f64::next_down(HALF_WIDTH);
                let w_edge = sign * HALF_WIDTH;
                let w_out = sign * f64::next_up(HALF_WIDTH);
                let (f_in, fc_in, c) = force_at(heading, d, u, w_in, vel);
                let (f_edge, _, _) = force_at(heading, d, u, w_edge, vel);
                let (f_out, fc_out, _) = force_at(heading, d, u, w_out, vel);
                let p_in = world(&c, u, w_in);
                let p_edge = world(&c, u, w_edge);
                let p_out = world(&c, u, w_out);
                assert!(c.in_channel(p_in) && !c.in_channel(p_edge) && !c.in_channel(p_out));
                let notch = notch_law(&c, p_in, vel, d);
                let body = body_law(&c, p_out, d);
                // Analytic side-wall law at h ~ 0: eps_W / d^2 * d along -t (into the
                // channel) plus the dashpot on the velocity along that normal.
                let t = c.tangent();
                let n = [-sign * t[0], -sign * t[1]];
                let vn = vel[0] * n[0] + vel[1] * n[1];
                let fm = EPS_W / (d * d) * d - 25.0 * vn;
                let analytic_notch = [fm * n[0], fm * n[1]];
                // Analytic body law: eps / d_iC^2 (d_iC - r) along the radius.
                let dic = 0.5 * d + R;
                let r = (u * u + 1.0).sqrt();
                let bm = EPS / (dic * dic) * (dic - r) / r;
                let analytic_body = [bm * p_out[0], bm * p_out[1]];
                println!(
                    "e = {heading:?}, d = {d}, w = {sign:+}(width/2): in-channel force {f_in:?}, \
                     edge/outside force {f_out:?}"
                );
                assert!(close(f_in, notch), "{f_in:?} vs notch law {notch:?}");
                assert!(close(f_out, body), "{f_out:?} vs body law {body:?}");
                assert!(
                    close(f_edge, body_law(&c, p_edge, d)),
                    "edge must use the body law"
                );
                assert!(
                    (f_in[0] - analytic_notch[0]).abs() < 1e-9
                        && (f_in[1] - analytic_notch[1]).abs() < 1e-9
                );
                assert!(
                    (f_out[0] - analytic_body[0]).abs() < 1e-9
                        && (f_out[1] - analytic_body[1]).abs() < 1e-9
                );
                let jump = ((f_in[0] - f_out[0]).powi(2) + (f_in[1] - f_out[1]).powi(2)).sqrt();
                assert!(jump > 0.1, "laws should differ here: jump {jump}");
                // Reaction on the cruiser.
                assert!(
                    close(fc_in, [-f_in[0], -f_in[1]]) && close(fc_out, [-f_out[0], -f_out[1]])
                );
            }
            // Bottom edge, u = R - depth, on the axis w = 0.
            let u_edge = R - DEPTH;
            let u_in = f64::next_up(u_edge);
            let (f_in, _, c) = force_at(heading, d, u_in, 0.0, vel);
            let (f_edge, _, _) = force_at(heading, d, u_edge, 0.0, vel);
            let (f_out, _, _) = force_at(heading, d, f64::next_down(u_edge), 0.0, vel);
            let p_in = world(&c, u_in, 0.0);
            assert!(c.in_channel(p_in) && !c.in_channel(world(&c, u_edge, 0.0)));
            assert!(close(f_in, notch_law(&c, p_in, vel, d)));
            assert!(close(f_edge, body_law(&c, world(&c, u_edge, 0.0), d)));
            assert!(close(
                f_out,
                body_law(&c, world(&c, f64::next_down(u_edge), 0.0), d)
            ));
            // Bottom wall at h ~ 0 pushes along +e; the body at r = R - 2 along +e too,
            // but with a different magnitude.
            let e = c.heading;
            let fm = EPS_W / d - 25.0 * (vel[0] * e[0] + vel[1] * e[1]);
            assert!((f_in[0] - fm * e[0]).abs() < 1e-9 && (f_in[1] - fm * e[1]).abs() < 1e-9);
            let dic = 0.5 * d + R;
            let bm = EPS / (dic * dic) * (dic - u_edge);
            assert!((f_edge[0] - bm * e[0]).abs() < 1e-9 && (f_edge[1] - bm * e[1]).abs() < 1e-9);
            assert!(((f_in[0] - f_edge[0]).powi(2) + (f_in[1] - f_edge[1]).powi(2)).sqrt() > 0.1);
        }
    }
}

/// Random discs around a free cruiser (heading `e`, general direction): a ring
/// straddling the circular edge, some in the notch channel, overlapping each other.
fn crowd(seed: u64, centre: [f64; 2], side: f64) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let c = paper_cruiser(centre, [0.6, 0.8]);
    let mut discs = Vec::new();
    let d_of = |rng: &mut ChaCha8Rng| {
        if rng.random_bool(0.5) {
            D_SMALL
        } else {
            D_LARGE
        }
    };
    for _ in 0..60 {
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        let r = rng.random_range(R - 0.4..R + 0.6);
        let d = d_of(&mut rng);
        let v = [rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05)];
        discs.push(Disc::new(
            d,
            [centre[0] + r * a.cos(), centre[1] + r * a.sin()],
            v,
        ));
    }
    for _ in 0..12 {
        let u = rng.random_range(R - DEPTH + 0.2..R + 0.4);
        let w = rng.random_range(-0.95..0.95);
        let d = d_of(&mut rng);
        let p = world(&c, u, w);
        let v = [rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05)];
        discs.push(Disc::new(d, [centre[0] + p[0], centre[1] + p[1]], v));
    }
    let mut c = c;
    c.vel = [0.01, -0.02];
    system(side, &discs, Some(c))
}

fn breakdown(sys: &System, m: &ModelParams) -> Breakdown {
    let mut cand = Candidates::default();
    BruteForce::default().update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &LawContext::new(m), &mut b);
    b
}

fn nonzero(v: &[[f64; 2]]) -> usize {
    v.iter().filter(|f| f[0] != 0.0 || f[1] != 0.0).count()
}

#[test]
fn newton_third_law_all_pair_types_including_cruiser() {
    // g = 0, walls 30 away: the total force must vanish.
    let sys = crowd(7, [0.0, 0.0], SIDE);
    let m = model(0.5, 0.0, 0.01);
    let b = breakdown(&sys, &m);
    let (np, nb, nn) = (nonzero(&b.pair), nonzero(&b.body), nonzero(&b.notch));
    println!("contacts: {np} discs with pair forces, {nb} on the body, {nn} on notch walls");
    assert!(
        np > 10 && nb > 10 && nn > 3,
        "scene must exercise every pair type"
    );
    assert_eq!(nonzero(&b.wall), 0);
    let mut sum = b.cruiser_force;
    for i in 0..sys.particles.len() {
        let f = b.total(i);
        sum[0] += f[0];
        sum[1] += f[1];
    }
    println!("breakdown: sum of all forces = {sum:?}");
    assert!(sum[0].abs() < 1e-13 && sum[1].abs() < 1e-13);

    // The integrator's own force arrays (Verlet-list candidates, SumSink).
    let sim = simulation(sys.clone(), m.clone());
    let p = &sim.sys.particles;
    let fc = sim.sys.cruiser.as_ref().unwrap().force;
    let sum = [
        p.fx.iter().sum::<f64>() + fc[0],
        p.fy.iter().sum::<f64>() + fc[1],
    ];
    println!("simulation: sum of all forces = {sum:?}");
    assert!(sum[0].abs() < 1e-13 && sum[1].abs() < 1e-13);

    // Momentum over a run: conserved up to round-off.
    let mut sim = sim;
    // The random crowd starts with deep body overlaps (up to 0.9): not a runaway.
    sim.max_overlap = 2.0;
    let p0 = sim.sys.momentum();
    sim.run(2_000).unwrap();
    let p1 = sim.sys.momentum();
    let dp = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
    println!("momentum change over 2000 steps: {dp:.2e}");
    assert!(dp < 1e-12, "momentum changed by {dp}");
}

#[test]
fn total_force_is_gravity_plus_walls() {
    // Gravity on, and the crowd pushed against the floor (cruiser 0.5 above it would
    // be a cruiser-wall contact, so keep the cruiser clear and let only discs touch).
    let g = 1e-3;
    let half = 0.5 * 24.0;
    let sys = crowd(11, [0.0, -half + R + 0.4], 24.0);
    let m = model(0.5, g, 0.01);
    let b = breakdown(&sys, &m);
    assert!(nonzero(&b.wall) > 0, "scene must touch the floor");
    let mut sum = b.cruiser_force;
    let mut wall = [0.0; 2];
    for i in 0..sys.particles.len() {
        let f = b.total(i);
        sum[0] += f[0];
        sum[1] += f[1];
        wall[0] += b.wall[i][0];
        wall[1] += b.wall[i][1];
    }
    let mass: f64 = sys.particles.m.iter().sum::<f64>() + sys.cruiser.as_ref().unwrap().mass;
    let expect = [wall[0], wall[1] - mass * g];
    println!("sum of forces {sum:?}, gravity + walls {expect:?}");
    assert!((sum[0] - expect[0]).abs() < 1e-13 && (sum[1] - expect[1]).abs() < 1e-13);
    // And the wall forces are the image-disc law: eps_W / d^2 (d - 2h) along the normal.
    let p = &sys.particles;
    for i in 0..p.len() {
        let hy = p.y[i] + half;
        let fy_th = if hy < 0.5 * p.d[i] {
            EPS_W / (p.d[i] * p.d[i]) * (p.d[i] - 2.0 * hy)
        } else {
            0.0
        };
        assert!(
            (b.wall[i][1] - fy_th).abs() < 1e-13,
            "disc {i}: {} vs {fy_th}",
            b.wall[i][1]
        );
    }
}

#[test]
fn channel_edge_beyond_the_notch_wall_jumps_over_a_hundredfold() {
    // The point of REPRODUCTION.md's notch-mouth limit cycle: a large grain at
    // u = 7.95, past the end of the side wall (u_end = sqrt(R^2 - 1) = 7.4935),
    // crossing the channel edge w = -width/2. Inside, the wall's end acts as a
    // corner at distance h; outside, the body law at distance r. Both analytic.
    let (d, u) = (D_LARGE, 7.95);
    let vel = [0.0, 0.0];
    let (f_in, _, c) = force_at([1.0, 0.0], d, u, f64::next_up(-HALF_WIDTH), vel);
    let (f_out, _, _) = force_at([1.0, 0.0], d, u, -HALF_WIDTH, vel);
    assert!(c.in_channel(world(&c, u, f64::next_up(-HALF_WIDTH))));
    assert!(!c.in_channel(world(&c, u, -HALF_WIDTH)));
    let u_end = (R * R - HALF_WIDTH * HALF_WIDTH).sqrt();
    let h = u - u_end;
    let corner = EPS_W / (d * d) * (d - 2.0 * h);
    let dic = 0.5 * d + R;
    let body = EPS / (dic * dic) * (dic - (u * u + 1.0).sqrt());
    let norm = |f: [f64; 2]| f[0].hypot(f[1]);
    assert!((norm(f_in) - corner).abs() < 1e-9, "{f_in:?} vs {corner}");
    assert!((norm(f_out) - body).abs() < 1e-9, "{f_out:?} vs {body}");
    // 0.497 against 0.0036: the 137x jump quoted in REPRODUCTION.md.
    assert!((corner - 0.497).abs() < 1e-3 && (body - 0.00363).abs() < 1e-4);
    assert!(norm(f_in) / norm(f_out) > 130.0);
}

#[test]
fn shift_of_a_pocket_centre_grain_stores_the_analytic_body_energy() {
    // REPRODUCTION.md, finding 2: a small grain at the pocket centre (u = R - 1)
    // shifted by -(R + delta) e lands 1 + delta from the cruiser's centre, with body
    // overlap d_iC - (1 + delta) and energy eps overlap^2 / (2 d_iC^2).
    let m = model(0.5, 0.0, 0.01);
    let mut energies = Vec::new();
    for (delta, expected) in [(0.5, 0.331), (2.0, 0.197), (3.5, 0.0975)] {
        let c = paper_cruiser([0.0, 0.0], [1.0, 0.0]);
        let pos = world(&c, R - 1.0, 0.0);
        let mut sys = system(SIDE, &[Disc::new(D_SMALL, pos, [0.0, 0.0])], Some(c));
        assert_eq!(
            cruiser::protocol::ejection::shift_pocketed(&mut sys, delta).len(),
            1
        );
        let e = breakdown(&sys, &m).energy[0];
        let dic = 0.5 * D_SMALL + R;
        let overlap = dic - (1.0 + delta);
        assert!(rel_err(e, EPS * overlap * overlap / (2.0 * dic * dic)) < 1e-12);
        assert!((e - expected).abs() < 5e-4, "delta {delta}: {e}");
        energies.push(e);
    }
    // 3.4x more stored energy for the strongest shift than for the weakest.
    assert!(energies[0] / energies[2] > 3.3 && energies[0] / energies[2] < 3.5);
}
