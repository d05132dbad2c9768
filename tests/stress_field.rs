//! The coarse-grained stress field (issue 16): a settled pile has the hydrostatic
//! profile, the field integrates to the discrete total virial, one contact's
//! field is its analytic line integral, and the cruiser-frame field does not
//! depend on where the cruiser is or which way it heads.

mod common;

use common::{model, simulation, system, Disc};
use cruiser::analysis::stress::contacts::{collect, Contact};
use cruiser::analysis::stress::field::{coarse_grain, Grid};
use cruiser::analysis::stress::frame::Frame;
use cruiser::analysis::stress::kernel::Lucy;
use cruiser::analysis::stress::tensor::Tensor2;
use cruiser::analysis::stress::virial::{contact_virial, total_virial};
use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::brute_force::BruteForce;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::forces::{accumulate, Breakdown, LawContext};
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::params::ModelParams;
use cruiser::model::system::System;
use rand::{Rng, SeedableRng};

fn contacts(sys: &System, m: &ModelParams) -> Vec<Contact> {
    let mut c = Candidates::default();
    BruteForce::default().update(sys, &mut c);
    collect(sys, &c, m).unwrap()
}

/// 300 discs (half small, half large) dropped from a loose lattice onto the
/// floor of a box of side 30 under g = 1e-3, relaxed by the damped dynamics:
/// a pile about 13 d_s high with a free surface.
fn settled_pile() -> (System, ModelParams) {
    static PILE: std::sync::OnceLock<(System, ModelParams)> = std::sync::OnceLock::new();
    PILE.get_or_init(make_pile).clone()
}

fn make_pile() -> (System, ModelParams) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
    let mut discs = Vec::new();
    for row in 0..15 {
        for col in 0..20 {
            let d = if (row + col) % 2 == 0 { 1.0 } else { 1.4 };
            let x = -15.0 + 0.75 + 1.5 * col as f64 + rng.random_range(-0.04..0.04);
            let y = -15.0 + 0.75 + 1.45 * row as f64;
            discs.push(Disc::new(d, [x, y], [0.0; 2]));
        }
    }
    let m = model(0.5, 1e-3, 0.01);
    let mut sim = simulation(system(30.0, &discs, None), m.clone());
    sim.run(300_000).unwrap();
    let mut sys = sim.sys;
    // At rest: the contact law then has no dashpot part.
    sys.particles.vx.iter_mut().for_each(|v| *v = 0.0);
    sys.particles.vy.iter_mut().for_each(|v| *v = 0.0);
    (sys, m)
}

/// `Phi(s) = int_{-inf}^{s} psi_1`, with `psi_1` the kernel's marginal along
/// one axis, by Simpson's rule on both integrals (independent of the grid code).
fn marginal_cdf(k: &Lucy) -> impl Fn(f64) -> f64 {
    let c = k.cutoff;
    let simpson = |f: &dyn Fn(f64) -> f64, a: f64, b: f64, n: usize| {
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a + i as f64 * h);
        }
        s * h / 3.0
    };
    let psi1 = |t: f64| {
        let x = (c * c - t * t).max(0.0).sqrt();
        simpson(&|u| k.at_r2(u * u + t * t), -x, x, 2000)
    };
    let n = 3000;
    let dt = 2.0 * c / n as f64;
    let mut cdf = vec![0.0; n + 1];
    for i in 0..n {
        let a = -c + i as f64 * dt;
        cdf[i + 1] = cdf[i] + simpson(&psi1, a, a + dt, 4);
    }
    move |s: f64| {
        if s <= -c {
            return 0.0;
        }
        if s >= c {
            return 1.0;
        }
        let x = (s + c) / dt;
        let i = (x.floor() as usize).min(n - 1);
        cdf[i] + (x - i as f64) * (cdf[i + 1] - cdf[i])
    }
}

#[test]
fn settled_pile_has_the_hydrostatic_profile() {
    let (sys, m) = settled_pile();
    let g = m.gravity;
    let p = &sys.particles;
    // The engine's forces: how far from rest the pile is.
    let mut cand = Candidates::default();
    BruteForce::default().update(&sys, &mut cand);
    let mut b = Breakdown::new(p.len());
    accumulate(&sys, &cand, &LawContext::new(&m), &mut b);
    let residual: f64 = (0..p.len()).map(|i| b.total(i)[1].abs()).sum();
    let weight: f64 = p.m.iter().sum::<f64>() * g;
    assert!(
        residual < 1e-3 * weight,
        "not at rest: sum |F_y| = {residual:.3e}, weight {weight:.3e}"
    );
    let top = p.y.iter().copied().fold(f64::MIN, f64::max);
    let floor = -0.5 * sys.sim_box.side;
    assert!(top < 0.0, "a pile with a free surface, top at {top}");

    let k = Lucy::new(3.0);
    let grid = Grid::box_with_margin(&sys.sim_box, k.cutoff, 0.3);
    let f = coarse_grain(&contacts(&sys, &m), &Frame::lab(), &k, grid, &sys.sim_box);
    let phi = marginal_cdf(&k);
    // Gravity is a body force, carried by the contacts: in static equilibrium
    // d/dy int sigma_yy dx = -g int rho_cg dx exactly (Goldhirsch), so above
    // the floor contacts' reach (y > floor + c)
    //   S(y) = int sigma_yy(x, y) dx = g sum_i m_i Phi(y_i - y),
    // the coarse-grained weight above, up to the residual forces sum |F_y|;
    // the sharp weight above W(y) = g sum_{y_i > y} m_i differs from it by at
    // most g/2 times the mass within c of y (|Phi - step| <= 1/2 there): that is
    // the coarse-graining error of the profile.
    let (mut checked, mut worst_exact, mut worst_sharp) = (0, 0.0f64, 0.0f64);
    for iy in 0..grid.ny {
        let y = grid.node(0, iy)[1];
        if y < floor + k.cutoff || y > top + 1.0 {
            continue;
        }
        let s: f64 = (0..grid.nx)
            .map(|ix| f.sigma[iy * grid.nx + ix].yy)
            .sum::<f64>()
            * grid.h;
        let smooth: f64 = (0..p.len()).map(|i| g * p.m[i] * phi(p.y[i] - y)).sum();
        let sharp: f64 = (0..p.len())
            .filter(|&i| p.y[i] > y)
            .map(|i| g * p.m[i])
            .sum();
        let near: f64 = (0..p.len())
            .filter(|&i| (p.y[i] - y).abs() < k.cutoff)
            .map(|i| g * p.m[i])
            .sum();
        // The grid's sum along x of each kernel: 1e-5 of the contact's part.
        let tol = residual + 1e-4 * weight;
        assert!(
            (s - smooth).abs() <= tol,
            "y = {y}: S = {s:.6e}, g sum m Phi = {smooth:.6e}"
        );
        assert!(
            (s - sharp).abs() <= 0.5 * near + tol,
            "y = {y}: S = {s:.6e}, weight above {sharp:.6e}"
        );
        worst_exact = worst_exact.max((s - smooth).abs() / weight);
        if y < top - 2.0 * k.cutoff {
            worst_sharp = worst_sharp.max((s - sharp).abs() / sharp);
        }
        checked += 1;
    }
    assert!(checked > 20, "{checked} rows checked");
    // In the bulk (two cutoffs below the surface) what is left is the layering
    // of the discs: measured 2.3 % for this pile; a wrong sign, factor or
    // missing contact kind would be tens of per cent.
    assert!(
        worst_sharp < 0.05,
        "bulk deviation from the weight above {worst_sharp:.3}"
    );
    eprintln!(
        "hydrostatic: {checked} rows, |S - g sum m Phi| <= {worst_exact:.2e} W, |S - W(y)| / W(y) <= {worst_sharp:.2e} deeper than 2c below the top (residual {:.2e} W)",
        residual / weight
    );
}

#[test]
fn field_integrates_to_the_total_virial() {
    let (sys, m) = settled_pile();
    let cs = contacts(&sys, &m);
    let w = total_virial(&cs);
    let k = Lucy::new(3.0);
    let grid = Grid::box_with_margin(&sys.sim_box, k.cutoff, 0.3);
    let f = coarse_grain(&cs, &Frame::lab(), &k, grid, &sys.sim_box);
    let i = f.integral();
    // Each contact's kernel sums to 1 within 1.1e-5 on this grid (kernel.rs).
    let bound = 1.1e-5 * cs.iter().map(|c| contact_virial(c).max_abs()).sum::<f64>();
    for (a, b) in [(i.xx, w.xx), (i.xy, w.xy), (i.yx, w.yx), (i.yy, w.yy)] {
        assert!((a - b).abs() <= bound, "{i:?} vs {w:?} (bound {bound:.2e})");
    }
    // With a cruiser and the notch too, in the cruiser's frame.
    let sys = packing_with_cruiser([1.0, 0.0]);
    let m = model(0.5, 1e-3, 0.01);
    let cs = contacts(&sys, &m);
    let c = sys.cruiser.as_ref().unwrap();
    let frame = Frame::cruiser(c);
    // A window holding every branch plus the cutoff.
    let grid = Grid::centred(sys.sim_box.side * 0.75 + k.cutoff, 0.3);
    let f = coarse_grain(&cs, &frame, &k, grid, &sys.sim_box);
    let w = total_virial(&cs).in_basis(frame.ex, frame.ey);
    let i = f.integral();
    let bound = 1.1e-5 * cs.iter().map(|c| contact_virial(c).max_abs()).sum::<f64>();
    for (a, b) in [(i.xx, w.xx), (i.xy, w.xy), (i.yx, w.yx), (i.yy, w.yy)] {
        assert!((a - b).abs() <= bound, "{i:?} vs {w:?} (bound {bound:.2e})");
    }
}

#[test]
fn one_contact_field_is_its_line_integral() {
    // A pair at 30 degrees and a disc on the floor: sigma(x) = W int psi(x - x_o
    // - s b) ds, against Simpson's rule with 4000 intervals.
    let th = 30f64.to_radians();
    let r = 1.12;
    let xj = [0.2, 0.1];
    let xi = [xj[0] + r * th.cos(), xj[1] + r * th.sin()];
    let sys = system(
        20.0,
        &[
            Disc::new(1.0, xi, [0.0; 2]),
            Disc::new(1.4, xj, [0.0; 2]),
            Disc::new(1.0, [5.0, -9.6], [0.0; 2]),
        ],
        None,
    );
    let m = ModelParams::default();
    let cs = contacts(&sys, &m);
    assert_eq!(cs.len(), 2);
    for c in [1.0, 3.0] {
        let k = Lucy::new(c);
        let grid = Grid::box_with_margin(&sys.sim_box, c, 0.1 * c);
        let f = coarse_grain(&cs, &Frame::lab(), &k, grid, &sys.sim_box);
        let peak = cs
            .iter()
            .map(|c| contact_virial(c).max_abs())
            .fold(0.0, f64::max)
            * k.at_r2(0.0);
        let mut worst = 0.0f64;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..400 {
            let ix = rng.random_range(0..grid.nx);
            let iy = rng.random_range(0..grid.ny);
            let x = grid.node(ix, iy);
            let mut expect = Tensor2::ZERO;
            for ct in &cs {
                let n = 4000;
                let b = ct.branch();
                let psi = |s: f64| {
                    let (dx, dy) = (x[0] - ct.xo[0] - s * b[0], x[1] - ct.xo[1] - s * b[1]);
                    k.at_r2(dx * dx + dy * dy)
                };
                let mut integral = psi(0.0) + psi(1.0);
                for q in 1..n {
                    integral += if q % 2 == 1 { 4.0 } else { 2.0 } * psi(q as f64 / n as f64);
                }
                expect.add_scaled(&contact_virial(ct), integral / (3.0 * n as f64));
            }
            let got = f.sigma[iy * grid.nx + ix];
            for (a, b) in [
                (got.xx, expect.xx),
                (got.xy, expect.xy),
                (got.yy, expect.yy),
            ] {
                worst = worst.max((a - b).abs() / peak);
            }
        }
        // The composite Gauss rule (pieces <= c/4): ~1e-6 of the peak.
        assert!(worst < 1e-5, "cutoff {c}: worst {worst:.2e} of the peak");
    }
}

/// A packing with a cruiser heading `e` at `0.1 L` behind the centre, moved a
/// few hundred steps (velocities, dashpots) so that all contact kinds occur.
fn packing_with_cruiser(e: [f64; 2]) -> System {
    let mut sys = cruiser::model::lattice::jittered_lattice(900, 16);
    let side = sys.sim_box.side;
    let c = Cruiser::new(
        [-0.1 * side * e[0], -0.1 * side * e[1]],
        0.22 * side,
        e,
        Notch::default(),
    );
    let keep: Vec<bool> = (0..sys.particles.len())
        .map(|i| {
            let p = &sys.particles;
            (p.x[i] - c.pos[0]).hypot(p.y[i] - c.pos[1]) > c.radius - 0.2
                || c.in_channel([p.x[i], p.y[i]])
        })
        .collect();
    sys.particles.retain(|i| keep[i]);
    sys.cruiser = Some(c);
    let mut sim = simulation(sys, model(0.5, 1e-3, 0.01));
    sim.run(300).unwrap();
    sim.sys
}

/// `sys` turned by +90 degrees about the box centre: `(x, y) -> (-y, x)`
/// (exact in floating point), velocities and heading too.
fn turned(sys: &System) -> System {
    let mut s = sys.clone();
    let p = &mut s.particles;
    for i in 0..p.len() {
        (p.x[i], p.y[i]) = (-p.y[i], p.x[i]);
        (p.vx[i], p.vy[i]) = (-p.vy[i], p.vx[i]);
    }
    let c = s.cruiser.as_mut().unwrap();
    c.pos = [-c.pos[1], c.pos[0]];
    c.vel = [-c.vel[1], c.vel[0]];
    c.heading = [-c.heading[1], c.heading[0]];
    s
}

#[test]
fn cruiser_frame_field_does_not_depend_on_the_heading() {
    // Without gravity (it would not turn with the packing).
    let m = model(0.5, 0.0, 0.01);
    let a = packing_with_cruiser([1.0, 0.0]);
    let b = turned(&a);
    assert_eq!(b.cruiser.as_ref().unwrap().heading, [0.0, 1.0]);
    let k = Lucy::new(3.0);
    let field = |s: &System| {
        let c = s.cruiser.as_ref().unwrap();
        coarse_grain(
            &contacts(s, &m),
            &Frame::cruiser(c),
            &k,
            Grid::centred(2.0 * c.radius, 0.3),
            &s.sim_box,
        )
    };
    let (fa, fb) = (field(&a), field(&b));
    let scale = fa.sigma.iter().map(Tensor2::max_abs).fold(0.0, f64::max);
    assert!(scale > 0.0);
    for (p, q) in fa.sigma.iter().zip(&fb.sigma) {
        for (u, v) in [(p.xx, q.xx), (p.xy, q.xy), (p.yx, q.yx), (p.yy, q.yy)] {
            assert!((u - v).abs() <= 1e-12 * scale, "{p:?} vs {q:?}");
        }
    }
    assert_eq!(fa.inside, fb.inside);
}

#[test]
fn heading_up_cruiser_frame_is_the_lab_frame_moved_to_the_cruiser() {
    let m = model(0.5, 1e-3, 0.01);
    let sys = packing_with_cruiser([0.0, 1.0]);
    let c = sys.cruiser.as_ref().unwrap();
    let cs = contacts(&sys, &m);
    let k = Lucy::new(3.0);
    let cg = Grid::centred(1.5 * c.radius, 0.3);
    let fc = coarse_grain(&cs, &Frame::cruiser(c), &k, cg, &sys.sim_box);
    // The same nodes in the lab.
    let lg = Grid {
        x0: c.pos[0] + cg.x0,
        y0: c.pos[1] + cg.y0,
        ..cg
    };
    let fl = coarse_grain(&cs, &Frame::lab(), &k, lg, &sys.sim_box);
    let scale = fl.sigma.iter().map(Tensor2::max_abs).fold(0.0, f64::max);
    for (p, q) in fc.sigma.iter().zip(&fl.sigma) {
        assert!((p.xx - q.xx).abs() <= 1e-9 * scale && (p.yy - q.yy).abs() <= 1e-9 * scale);
        assert!((p.xy - q.xy).abs() <= 1e-9 * scale);
    }
}
