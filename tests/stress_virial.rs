//! Virial tests of the stress tools (issue 16): a two-disc contact gives the
//! analytic tensor, the per-particle virials add up to the total virial, the
//! total virial is what the engine's own force sums give, and in a static
//! packing the mean contact stress is the pressure on the walls.

mod common;

use common::{model, simulation, system, Disc};
use cruiser::analysis::stress::contacts::{collect, collect_state, ContactKind, StressError};
use cruiser::analysis::stress::tensor::Tensor2;
use cruiser::analysis::stress::virial::{kind_virial, particle_virials, total_virial};
use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::brute_force::BruteForce;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::forces::{accumulate, Breakdown, LawContext};
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::params::ModelParams;
use cruiser::model::system::System;

fn close(a: &Tensor2, b: &Tensor2, tol: f64) -> bool {
    let s = b.max_abs().max(1e-300);
    [(a.xx, b.xx), (a.xy, b.xy), (a.yx, b.yx), (a.yy, b.yy)]
        .iter()
        .all(|(p, q)| (p - q).abs() <= tol * s)
}

fn brute(sys: &System) -> Candidates {
    let mut c = Candidates::default();
    BruteForce::default().update(sys, &mut c);
    c
}

#[test]
fn two_disc_contact_gives_the_analytic_tensor() {
    // A small and a large disc overlapping by delta along a 30-degree line,
    // approaching each other (the dashpot acts too), far from the walls.
    let (di, dj) = (1.0, 1.4);
    let (ai, aj) = (0.5 * di, 0.5 * dj);
    let dij = 0.5 * (di + dj);
    let delta = 0.08;
    let r = dij - delta;
    let th = 30f64.to_radians();
    let n = [th.cos(), th.sin()]; // from j to i
    let xj = [0.3, -0.2];
    let xi = [xj[0] + r * n[0], xj[1] + r * n[1]];
    let vn = -0.01; // v_ij . n: approaching
    let vi = [0.5 * vn * n[0], 0.5 * vn * n[1]];
    let vj = [-0.5 * vn * n[0], -0.5 * vn * n[1]];
    let sys = system(40.0, &[Disc::new(di, xi, vi), Disc::new(dj, xj, vj)], None);
    let m = model(0.5, 0.0, 0.01);
    let contacts = collect(&sys, &brute(&sys), &m).unwrap();
    assert_eq!(contacts.len(), 1);
    let c = &contacts[0];
    assert_eq!(c.kind, ContactKind::Pair);
    // MODEL.md: |f| = eps / d_ij^2 delta - b (v_ij . n), along n.
    let fmag = delta / (dij * dij) - 0.5 * vn;
    let nn = Tensor2::outer(n, n);
    let expect_total = nn.scaled(r * fmag);
    assert!(close(&total_virial(&contacts), &expect_total, 1e-12));
    // Contact point in the middle of the overlap: shares (a - delta/2) |f| n n.
    let (w, z) = particle_virials(2, &contacts);
    assert_eq!(z, vec![1, 1]);
    assert!(close(&w[0], &nn.scaled((ai - 0.5 * delta) * fmag), 1e-12));
    assert!(close(&w[1], &nn.scaled((aj - 0.5 * delta) * fmag), 1e-12));
    // Compressive positive: the normal-normal component is the positive one.
    assert!(expect_total.pressure() > 0.0);
    let t = [-n[1], n[0]];
    let turned = total_virial(&contacts).in_basis(n, t);
    assert!((turned.xx - r * fmag).abs() < 1e-14 && turned.yy.abs() < 1e-15);
}

#[test]
fn wall_and_cruiser_contacts_give_their_analytic_tensors() {
    // A disc pressed into the floor, one into the cruiser's body (partly and
    // wholly: the soft body law lets discs sink in), one into a notch wall.
    let side = 40.0;
    let c = Cruiser::new([0.0, 0.0], 6.0, [0.0, 1.0], Notch::default());
    let (d, h) = (1.0, 0.45); // floor: overlap d - 2h = 0.1
    let floor = [5.0, -20.0 + h];
    let body_r = 6.0 + 0.5 - 0.2; // body overlap 0.2 at angle -60 deg
    let ang = -60f64.to_radians();
    let body = [body_r * ang.cos(), body_r * ang.sin()];
    let deep = [-2.0, -3.0]; // wholly inside the body: r + a < R
    let notch = [0.0, 4.0 + 0.4]; // 0.4 above the notch bottom (u = 4), in the channel
    let sys = system(
        side,
        &[
            Disc::new(d, floor, [0.0; 2]),
            Disc::new(d, body, [0.0; 2]),
            Disc::new(d, deep, [0.0; 2]),
            Disc::new(d, notch, [0.0; 2]),
        ],
        Some(c),
    );
    let m = ModelParams::default();
    let contacts = collect(&sys, &brute(&sys), &m).unwrap();
    let kinds: Vec<ContactKind> = contacts.iter().map(|c| c.kind).collect();
    assert_eq!(
        kinds,
        vec![
            ContactKind::Wall,
            ContactKind::Body,
            ContactKind::Body,
            ContactKind::Notch
        ]
    );
    let (w, _) = particle_virials(4, &contacts);
    // Floor: image-disc law eps_W/d^2 (d - 2h) along +y, contact point on the
    // floor, branch h: W_yy = h * 2 * 0.1.
    assert!(close(
        &w[0],
        &Tensor2 {
            yy: h * 2.0 * 0.1,
            ..Tensor2::ZERO
        },
        1e-12
    ));
    // Body: eps/(a + R)^2 * 0.2 along the radius, the load entering at the
    // disc's surface: branch a = 0.5.
    let k = 1.0 / (6.5f64 * 6.5);
    let n = [ang.cos(), ang.sin()];
    assert!(close(
        &w[1],
        &Tensor2::outer(n, n).scaled(0.5 * k * 0.2),
        1e-12
    ));
    // Wholly inside: still compressive, branch a along the radius.
    let rd = deep[0].hypot(deep[1]);
    let nd = [deep[0] / rd, deep[1] / rd];
    let fd = k * (6.5 - rd);
    assert!(close(
        &w[2],
        &Tensor2::outer(nd, nd).scaled(0.5 * fd),
        1e-12
    ));
    assert!(w[2].pressure() > 0.0);
    // Notch bottom: image law along +y with h = 0.4: W_yy = 0.4 * 2 * 0.2.
    assert!(close(
        &w[3],
        &Tensor2 {
            yy: 0.4 * 2.0 * 0.2,
            ..Tensor2::ZERO
        },
        1e-12
    ));
    assert_eq!(contacts[3].segment, Some(0));
    // Every recorded force is the engine's (Breakdown of the law loop).
    let mut b = Breakdown::new(4);
    accumulate(&sys, &brute(&sys), &LawContext::new(&m), &mut b);
    assert_eq!(contacts[0].f, b.wall[0]);
    assert_eq!(contacts[1].f, b.body[1]);
    assert_eq!(contacts[3].f, b.notch[3]);
}

/// A packing of `n` discs with the paper's cruiser heading +x, moved a few
/// hundred steps so that velocities (and dashpots) are not zero.
fn packing_with_cruiser(n: usize) -> System {
    let mut sys = cruiser::model::lattice::jittered_lattice(n, 16);
    let side = sys.sim_box.side;
    let c = Cruiser::new(
        [-0.1 * side, 0.0],
        0.22 * side,
        [1.0, 0.0],
        Notch::default(),
    );
    let r = c.radius;
    let (cx, cy) = (c.pos[0], c.pos[1]);
    let keep: Vec<bool> = (0..sys.particles.len())
        .map(|i| {
            let p = &sys.particles;
            (p.x[i] - cx).hypot(p.y[i] - cy) > r - 0.2 || c.in_channel([p.x[i], p.y[i]])
        })
        .collect();
    sys.particles.retain(|i| keep[i]);
    sys.cruiser = Some(c);
    let mut sim = simulation(sys, model(0.5, 1e-3, 0.01));
    sim.run(300).unwrap();
    sim.sys
}

#[test]
fn particle_virials_add_up_to_the_total_and_match_the_engine() {
    let sys = packing_with_cruiser(900);
    let m = model(0.5, 1e-3, 0.01);
    let contacts = collect(&sys, &brute(&sys), &m).unwrap();
    for k in [
        ContactKind::Pair,
        ContactKind::Wall,
        ContactKind::Body,
        ContactKind::Notch,
    ] {
        assert!(
            contacts.iter().any(|c| c.kind == k),
            "the test packing has {k:?} contacts"
        );
    }
    let total = total_virial(&contacts);
    let (w, _) = particle_virials(sys.particles.len(), &contacts);
    let mut sum = Tensor2::ZERO;
    for t in &w {
        sum.add_scaled(t, 1.0);
    }
    assert!(close(&sum, &total, 1e-12), "{sum:?} vs {total:?}");

    // Independent of the recorder: the engine's per-particle sums.
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(&sys, &brute(&sys), &LawContext::new(&m), &mut b);
    let p = &sys.particles;
    // Pairs: sum_pairs (x_i - x_j) (x) f_ij = sum_i x_i (x) F_i^pair.
    let mut pairs = Tensor2::ZERO;
    for i in 0..p.len() {
        pairs.add_scaled(&Tensor2::outer([p.x[i], p.y[i]], b.pair[i]), 1.0);
    }
    assert!(close(
        &kind_virial(&contacts, ContactKind::Pair),
        &pairs,
        1e-9
    ));
    // Walls: the branch is the distance to the wall along its normal, so
    // W_xx = sum h_x |F_x|, W_yy = sum h_y |F_y| (a corner disc has both).
    let half = 0.5 * sys.sim_box.side;
    let mut walls = Tensor2::ZERO;
    for i in 0..p.len() {
        let f = b.wall[i];
        if f[0] != 0.0 {
            let h = if f[0] > 0.0 {
                p.x[i] + half
            } else {
                half - p.x[i]
            };
            walls.xx += h * f[0].abs();
        }
        if f[1] != 0.0 {
            let h = if f[1] > 0.0 {
                p.y[i] + half
            } else {
                half - p.y[i]
            };
            walls.yy += h * f[1].abs();
        }
    }
    assert!(close(
        &kind_virial(&contacts, ContactKind::Wall),
        &walls,
        1e-12
    ));
    // The cruiser's contacts carry its whole contact force.
    let on_cruiser = contacts
        .iter()
        .filter(|c| matches!(c.kind, ContactKind::Body | ContactKind::Notch))
        .fold([0.0; 2], |a, c| [a[0] - c.f[0], a[1] - c.f[1]]);
    let cm = sys.cruiser.as_ref().unwrap().mass;
    let engine = [b.cruiser_force[0], b.cruiser_force[1] + cm * 1e-3];
    assert!((on_cruiser[0] - engine[0]).abs() < 1e-12 && (on_cruiser[1] - engine[1]).abs() < 1e-12);
    // Any detector gives the same contacts: the native one of `collect_state`.
    let native = collect_state(&sys, &m).unwrap();
    assert_eq!(native.len(), contacts.len());
    assert!(close(&total_virial(&native), &total, 1e-12));
}

#[test]
fn mean_contact_stress_is_the_wall_pressure_in_a_static_packing() {
    // A jammed packing without gravity: the lattice squeezed to phi ~ 0.89 and
    // brought to a minimum of the elastic energy by FIRE (velocities zero after).
    let mut sys = cruiser::model::lattice::jittered_lattice(400, 3);
    let s = 0.97;
    sys.sim_box.side *= s;
    for i in 0..sys.particles.len() {
        sys.particles.x[i] *= s;
        sys.particles.y[i] *= s;
    }
    let m = model(0.0, 0.0, 0.01);
    let mut sim = simulation(sys, m.clone());
    let spec = cruiser::io::scenario::FireSpec {
        max_steps: 30_000,
        ..Default::default()
    };
    cruiser::protocol::fire::minimise(&mut sim, &spec);
    let sys = sim.sys;
    let contacts = collect(&sys, &brute(&sys), &m).unwrap();
    let w = total_virial(&contacts);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(&sys, &brute(&sys), &LawContext::new(&m), &mut b);
    let p = &sys.particles;
    let half = 0.5 * sys.sim_box.side;
    let (mut fx_walls, mut fy_walls) = (0.0, 0.0);
    // E = sum_i x_i (x) F_i: zero in static equilibrium.
    let mut e = Tensor2::ZERO;
    for i in 0..p.len() {
        fx_walls += b.wall[i][0].abs();
        fy_walls += b.wall[i][1].abs();
        e.add_scaled(&Tensor2::outer([p.x[i], p.y[i]], b.total(i)), 1.0);
    }
    // The identity behind it: W = sum_i x_i (x) F_i - sum_walls x_c (x) f, and
    // the walls' contact points lie on the walls, so W_xx = E_xx + (L/2) sum |F_x|.
    assert!(
        (w.xx - e.xx - half * fx_walls).abs() <= 1e-10 * w.xx,
        "{w:?} {e:?}"
    );
    assert!(
        (w.yy - e.yy - half * fy_walls).abs() <= 1e-10 * w.yy,
        "{w:?} {e:?}"
    );
    // Static: E is small, so the mean stress over the box, W / L^2, is the
    // pressure on its walls (each of two opposite walls carries sum |F| / 2
    // over the length L).
    assert!(e.max_abs() < 1e-3 * w.xx, "not static: {e:?} vs {w:?}");
    let l = sys.sim_box.side;
    for (wk, f) in [(w.xx, fx_walls), (w.yy, fy_walls)] {
        let (sigma, pw) = (wk / (l * l), 0.5 * f / l);
        assert!((sigma - pw).abs() <= 1e-3 * pw, "{sigma} vs {pw}");
        assert!(pw > 1e-4, "the packing is jammed: wall pressure {pw}");
    }
    // Torque balance makes the mean stress symmetric (central forces, normal
    // wall forces), up to the residual moment.
    assert!(
        ((w.xy - w.yx) - (e.xy - e.yx)).abs() <= 1e-10 * w.xx,
        "{w:?} {e:?}"
    );
}

#[test]
fn frictional_scenes_are_refused() {
    let sys = system(10.0, &[Disc::new(1.0, [0.0, 0.0], [0.0; 2])], None);
    let mut m = ModelParams::default();
    m.friction.pair.mu = 0.5;
    let err = collect_state(&sys, &m).unwrap_err();
    assert_eq!(err, StressError::Frictional);
    assert!(err.to_string().contains("frictional"));
}
