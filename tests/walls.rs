//! Box walls: the image-disc law `F = eps_W / d^2 (d - 2h) n`, `eps_W = 2 eps`.
//!
//! Analytic expectations used here:
//! - the wall law is a linear spring in `h` of stiffness `2 eps_W / d^2` with no
//!   dashpot, so a bounce with g = 0 is elastic: `e = 1`;
//! - at rest under gravity the wall force carries the weight `W` resting on it:
//!   `eps_W / d^2 delta = W`, i.e. `delta = d - 2h = W d^2 / eps_W`, and a disc of
//!   weight `m_2 g` resting on a disc below overlaps it by `m_2 g d_12^2 / eps`;
//! - in a corner the two walls act independently along their own normals.

mod common;

use common::{model, rel_err, simulation, system, Disc};
use cruiser::model::units::{disc_mass, D_LARGE, D_SMALL, EPS};

const SIDE: f64 = 20.0;
const HALF: f64 = 0.5 * SIDE;
/// `eps_W = 2 eps`, MODEL.md.
const EPS_W: f64 = 2.0 * EPS;

/// Bounce a disc of diameter `d` off the floor at `v0` (damping off, g = 0);
/// `phase` in [0, 1) shifts the first contact within a step. Returns `e`.
fn floor_bounce(d: f64, dt: f64, phase: f64) -> f64 {
    let v0 = 0.1;
    let y0 = -HALF + 0.5 * d + 0.02 + phase * v0 * dt;
    let sys = system(SIDE, &[Disc::new(d, [0.0, y0], [0.0, -v0])], None);
    let mut sim = simulation(sys, model(0.0, 0.0, dt));
    let mut touched = false;
    for _ in 0..1_000_000 {
        sim.step();
        let h = sim.sys.particles.y[0] + HALF;
        if h < 0.5 * d {
            touched = true;
        } else if touched {
            break;
        }
    }
    assert!(touched, "disc never reached the floor");
    sim.run(10).unwrap();
    let p = &sim.sys.particles;
    assert!(p.vy[0] > 0.0, "disc did not come back up: vy = {}", p.vy[0]);
    assert_eq!(p.vx[0], 0.0);
    p.vy[0] / v0
}

#[test]
fn floor_bounce_is_elastic_without_damping() {
    for (name, d) in [("small", D_SMALL), ("large", D_LARGE)] {
        let mut worst: f64 = 0.0;
        for k in 0..32 {
            let e = floor_bounce(d, 0.01, k as f64 / 32.0);
            worst = worst.max((e - 1.0).abs());
        }
        println!("{name} disc on the floor, dt = 0.01: worst |e - 1| over 32 phases = {worst:.3e}");
        assert!(worst < 1e-4, "{name}: wall bounce e off by {worst}");
    }
}

/// A two-disc column on the floor, damped by the pair dashpot, run to rest.
/// Returns (wall overlap of the bottom disc, pair overlap, largest speed left).
fn resting_column(d_bottom: f64, d_top: f64, g: f64) -> (f64, f64, f64) {
    let y1 = -HALF + 0.5 * d_bottom;
    let y2 = y1 + 0.5 * (d_bottom + d_top) + 0.05;
    // Equal x: the contact normal is exactly vertical, so the column cannot topple.
    let sys = system(
        SIDE,
        &[
            Disc::new(d_bottom, [0.0, y1], [0.0, 0.0]),
            Disc::new(d_top, [0.0, y2], [0.0, 0.0]),
        ],
        None,
    );
    let mut sim = simulation(sys, model(0.5, g, 0.01));
    sim.run(200_000).unwrap();
    let p = &sim.sys.particles;
    let wall_overlap = d_bottom - 2.0 * (p.y[0] + HALF);
    let pair_overlap = 0.5 * (d_bottom + d_top) - (p.y[1] - p.y[0]);
    let vmax = p.vy.iter().chain(&p.vx).fold(0.0f64, |a, v| a.max(v.abs()));
    (wall_overlap, pair_overlap, vmax)
}

/// The wall has no dashpot, so a lone disc on the floor never comes to rest; the
/// damping comes from a second disc resting on it (the pair dashpot damps both
/// modes of the column). The bottom disc then carries both weights.
#[test]
fn resting_overlap_on_floor_matches_weight_over_wall_stiffness() {
    let g = 1e-3;
    for (d1, d2) in [
        (D_SMALL, D_SMALL),
        (D_SMALL, D_LARGE),
        (D_LARGE, D_SMALL),
        (D_LARGE, D_LARGE),
    ] {
        let (m1, m2) = (disc_mass(d1), disc_mass(d2));
        let wall_th = (m1 + m2) * g * d1 * d1 / EPS_W;
        let d12 = 0.5 * (d1 + d2);
        let pair_th = m2 * g * d12 * d12 / EPS;
        let (wall, pair, vmax) = resting_column(d1, d2, g);
        let (ew, ep) = (rel_err(wall, wall_th), rel_err(pair, pair_th));
        println!(
            "column d = {d1} under {d2}: wall overlap {wall:.9e} (analytic {wall_th:.9e}, rel. err {ew:.2e}), \
             pair overlap rel. err {ep:.2e}, residual speed {vmax:.1e}"
        );
        assert!(vmax < 1e-10, "column not at rest: speed {vmax}");
        assert!(ew < 1e-6, "wall overlap rel. error {ew}");
        assert!(ep < 1e-6, "pair overlap rel. error {ep}");
    }
}

/// A lone disc placed at the analytic resting overlap `m g d^2 / eps_W` stays put:
/// the wall force balances its weight exactly.
#[test]
fn lone_disc_at_analytic_resting_overlap_stays_at_rest() {
    let g = 1e-3;
    for d in [D_SMALL, D_LARGE] {
        let delta = disc_mass(d) * g * d * d / EPS_W;
        let y = -HALF + 0.5 * (d - delta);
        let sys = system(SIDE, &[Disc::new(d, [0.0, y], [0.0, 0.0])], None);
        let mut sim = simulation(sys, model(0.5, g, 0.01));
        let f0 = sim.sys.particles.fy[0];
        sim.run(10_000).unwrap();
        let p = &sim.sys.particles;
        let drift = (p.y[0] - y).abs();
        println!("lone disc d = {d}: net force {f0:.2e}, drift after 1e4 steps {drift:.2e}");
        // Rounding of y ~ -L/2 (ulp ~ 2e-15) times the stiffness: ~1e-15 of a weight 1e-3.
        assert!(f0.abs() < 1e-9 * disc_mass(d) * g, "net force {f0}");
        assert!(
            drift < 1e-12 && p.vy[0].abs() < 1e-10,
            "drift {drift}, vy {}",
            p.vy[0]
        );
    }
}

#[test]
fn disc_in_corner_feels_both_walls() {
    // Static: a small disc 0.4 from the left wall and 0.45 from the floor.
    let (hx, hy) = (0.4, 0.45);
    let sys = system(
        SIDE,
        &[Disc::new(D_SMALL, [-HALF + hx, -HALF + hy], [0.0, 0.0])],
        None,
    );
    let sim = simulation(sys, model(0.5, 0.0, 0.01));
    let k = EPS_W / (D_SMALL * D_SMALL);
    let f = [sim.sys.particles.fx[0], sim.sys.particles.fy[0]];
    let f_th = [k * (D_SMALL - 2.0 * hx), k * (D_SMALL - 2.0 * hy)];
    println!("corner force {f:?}, analytic {f_th:?}");
    assert!(rel_err(f[0], f_th[0]) < 1e-12 && rel_err(f[1], f_th[1]) < 1e-12);

    // Dynamic: thrown into the corner, both velocity components reverse (e = 1 each).
    for (name, d) in [("small", D_SMALL), ("large", D_LARGE)] {
        let v = [-0.08, -0.05];
        let pos = [-HALF + 0.5 * d + 0.03, -HALF + 0.5 * d + 0.01];
        let sys = system(SIDE, &[Disc::new(d, pos, v)], None);
        let mut sim = simulation(sys, model(0.0, 0.0, 0.01));
        let mut both = false;
        for _ in 0..2_000 {
            sim.step();
            let p = &sim.sys.particles;
            let (hx, hy) = (p.x[0] + HALF, p.y[0] + HALF);
            both |= hx < 0.5 * d && hy < 0.5 * d;
        }
        let p = &sim.sys.particles;
        let (ex, ey) = (-p.vx[0] / v[0], -p.vy[0] / v[1]);
        println!("{name} disc into the corner: e_x = {ex:.8}, e_y = {ey:.8}");
        assert!(both, "{name}: never touched both walls at once");
        assert!((ex - 1.0).abs() < 1e-4 && (ey - 1.0).abs() < 1e-4);
    }
}
