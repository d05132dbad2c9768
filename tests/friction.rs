//! The frictional extension: Cundall-Strack tangential contacts with rotation.

use cruiser::engine::detection::native::VerletList;
use cruiser::engine::simulation::Simulation;
use cruiser::model::friction::FrictionModel;
use cruiser::model::params::ModelParams;
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::walls::SimBox;

fn system(side: f64, discs: &[(f64, [f64; 2], [f64; 2])]) -> System {
    let mut p = Particles::default();
    for (k, &(d, pos, vel)) in discs.iter().enumerate() {
        p.push(k as u64 + 1, d, d * d, pos, vel);
    }
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: None,
        time: 0.0,
    }
}

fn sim(sys: System, model: ModelParams) -> Simulation {
    Simulation::new(sys, model, Box::new(VerletList::new(0.3)))
}

/// A disc launched along the floor without spin slides with `a = -mu g`, then
/// rolls without slipping at `v = v0 / (1 + I / (m h^2))` (angular momentum about
/// the contact point is conserved; `h` is the lever arm, the centre height).
#[test]
fn sliding_disc_decelerates_at_mu_g_then_rolls_without_slipping() {
    let (mu, g, v0, d) = (0.2, 1e-3, 0.05, 1.0);
    let mut model = ModelParams {
        gravity: g,
        damping: 0.0,
        ..Default::default()
    };
    model.friction = FrictionModel::uniform(mu);
    let eps_w = model.eps_wall();
    let delta = d * d * g * d * d / eps_w; // m g d^2 / eps_W, m = d^2 = 1
    let h = 0.5 * (d - delta);
    let side = 40.0;
    let s = system(side, &[(d, [-15.0, -0.5 * side + h], [v0, 0.0])]);
    let mut sim = sim(s, model);
    // Sliding phase: check the deceleration at t = 10 (sliding ends at v0/(3 mu g) = 83).
    sim.run(1000).unwrap();
    let v = sim.sys.particles.vx[0];
    let expect = v0 - mu * g * 10.0;
    assert!(
        (v - expect).abs() < 2e-3 * v0,
        "sliding v = {v}, expected {expect}"
    );
    // Rolling: after several sliding times, averaged over the undamped tangential
    // spring's oscillation.
    sim.run(40_000).unwrap();
    let inertia = d * d * d * d / 8.0;
    let v_roll = v0 / (1.0 + inertia / (h * h));
    let (mut v, mut w) = (0.0, 0.0);
    for _ in 0..2000 {
        sim.run(1).unwrap();
        v += sim.sys.particles.vx[0] / 2000.0;
        w += sim.friction.as_ref().unwrap().omega[0] / 2000.0;
    }
    assert!(
        (v - v_roll).abs() < 2e-3 * v_roll,
        "rolling v = {v}, expected {v_roll}"
    );
    // Rolling without slipping: contact-point velocity v + omega h ~ 0 (omega < 0 rolling right).
    assert!(
        (v + w * h).abs() < 2e-3 * v_roll,
        "slip velocity {}",
        v + w * h
    );
}

/// A disc released at rest on the floor with gravity tilted by `theta`
/// (`model.gravity_tilt`: the floor is an incline). With `tan(theta) <= 3 mu` it
/// sticks and rolls: `a = g sin(theta) / (1 + I / (m h^2))`, which is
/// `(2/3) g sin(theta)` for `h = d/2`, and the contact point does not slip;
/// otherwise it slips with `a = g (sin(theta) - mu cos(theta))` and the slip
/// velocity grows. Cases on both sides of the boundary `tan(theta) = 3 mu`.
#[test]
fn disc_on_an_incline_rolls_or_slips_as_coulomb_says() {
    let (g, d) = (1e-3, 1.0);
    let theta_deg = 30.0f64;
    let theta = theta_deg.to_radians();
    let (sin, cos) = (theta.sin(), theta.cos());
    // tan(30) = 0.577: mu = 0.5 and 0.25 stick (3 mu = 1.5, 0.75), mu = 0.15 and
    // 0.1 slip (3 mu = 0.45, 0.3).
    for (mu, rolls) in [(0.5, true), (0.25, true), (0.15, false), (0.1, false)] {
        let mut model = ModelParams {
            gravity: g,
            gravity_tilt: theta_deg,
            damping: 0.0,
            ..Default::default()
        };
        model.friction = FrictionModel::uniform(mu);
        let eps_w = model.eps_wall();
        // Static overlap on the floor under the normal load m g cos(theta).
        let delta = d * d * g * cos * d * d / eps_w;
        let h = 0.5 * (d - delta);
        let side = 60.0;
        let s = system(side, &[(d, [-25.0, -0.5 * side + h], [0.0, 0.0])]);
        let mut sim = sim(s, model);
        // Least-squares slope (with intercept) of v(t) and of the slip velocity
        // v + omega h over 300 time units (many periods of the undamped
        // tangential spring, whose start-up oscillation rides on top).
        let steps = 30_000u64;
        let (mut st, mut sv, mut ss, mut stv, mut sts, mut stt) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for _ in 0..steps {
            sim.run(1).unwrap();
            let t = sim.sys.time;
            let v = sim.sys.particles.vx[0];
            let w = sim.friction.as_ref().unwrap().omega[0];
            st += t;
            sv += v;
            ss += v + w * h;
            stv += t * v;
            sts += t * (v + w * h);
            stt += t * t;
        }
        let k = steps as f64;
        let var = stt - st * st / k;
        let (a, a_slip) = ((stv - st * sv / k) / var, (sts - st * ss / k) / var);
        let inertia = d * d * d * d / 8.0;
        let a_roll = g * sin / (1.0 + inertia / (h * h));
        let a_slide = g * (sin - mu * cos);
        eprintln!(
            "mu {mu}: a = {a:.6e} (rolling {a_roll:.6e}, 2/3 g sin {:.6e}, sliding {a_slide:.6e}), slip acceleration {a_slip:.3e}",
            2.0 / 3.0 * g * sin
        );
        // It stays on the floor: no bounce, no lift-off.
        let y = sim.sys.particles.y[0];
        assert!((y - (-0.5 * side + h)).abs() < 1e-3 * d, "y = {y}");
        if rolls {
            assert!(
                (a - a_roll).abs() < 1e-3 * a_roll,
                "mu {mu}: a = {a}, rolling {a_roll}"
            );
            assert!((a - 2.0 / 3.0 * g * sin).abs() < 5e-3 * a_roll);
            assert!(
                a_slip.abs() < 3e-3 * a_roll,
                "mu {mu}: slipping at {a_slip}"
            );
        } else {
            assert!(
                (a - a_slide).abs() < 1e-3 * a_slide,
                "mu {mu}: a = {a}, sliding {a_slide}"
            );
            // The contact point accelerates: a - alpha h = g (sin - 3 mu cos) for
            // a disc with I = m h^2 / 2.
            let slip = a_slide - (mu * g * cos) * h * h / inertia;
            assert!(
                a_slip > 0.0 && (a_slip - slip).abs() < 1e-2 * slip,
                "mu {mu}: slip acceleration {a_slip}, expected {slip}"
            );
        }
    }
}

fn total_angular_momentum(sim: &Simulation) -> f64 {
    let p = &sim.sys.particles;
    let f = sim.friction.as_ref().unwrap();
    (0..p.len())
        .map(|i| p.m[i] * (p.x[i] * p.vy[i] - p.y[i] * p.vx[i]) + f.inertia(i) * f.omega[i])
        .sum()
}

/// Oblique impact of two discs away from walls: angular momentum (orbital plus
/// spin) is conserved; with damping the energy only decreases; with both dashpots
/// off it never exceeds its initial value (Coulomb sliding only dissipates).
#[test]
fn oblique_impact_conserves_angular_momentum_and_never_gains_energy() {
    for (b, gt) in [(0.5, 0.5), (0.0, 0.0)] {
        let mut model = ModelParams {
            gravity: 0.0,
            damping: b,
            ..Default::default()
        };
        model.friction = FrictionModel::uniform(0.4);
        model.friction.pair.gt_ratio = gt;
        let s = system(
            60.0,
            &[
                (1.0, [-2.0, 0.35], [0.3, 0.0]),
                (1.4, [0.0, 0.0], [0.0, 0.0]),
            ],
        );
        let mut sm = sim(s, model);
        let l0 = total_angular_momentum(&sm);
        let e0 = sm.energies().total();
        let mut emax: f64 = e0;
        let mut spun = 0.0f64;
        for _ in 0..1500 {
            sm.run(1).unwrap();
            emax = emax.max(sm.energies().total());
            spun = spun.max(sm.friction.as_ref().unwrap().omega[0].abs());
        }
        let l = total_angular_momentum(&sm);
        let e = sm.energies().total();
        assert!(
            spun > 1e-3,
            "friction must spin the discs (max |omega| = {spun})"
        );
        assert!(
            (l - l0).abs() < 1e-12 * (1.0 + l0.abs()),
            "angular momentum {l0} -> {l}"
        );
        assert!(
            emax <= e0 * (1.0 + 1e-3),
            "energy rose: {e0} -> max {emax} (b = {b})"
        );
        assert!(
            e < e0,
            "an oblique frictional impact dissipates ({e0} -> {e})"
        );
    }
}

/// Friction parameters with `mu = 0` build no tangential state and change no bit.
#[test]
fn mu_zero_reproduces_frictionless_results_bit_for_bit() {
    let discs: Vec<(f64, [f64; 2], [f64; 2])> = (0..60)
        .map(|k| {
            let (i, j) = ((k % 10) as f64, (k / 10) as f64);
            (
                if k % 2 == 0 { 1.0 } else { 1.4 },
                [-6.0 + 1.25 * i, -6.0 + 1.25 * j],
                [0.01 * (k % 7) as f64, -0.02],
            )
        })
        .collect();
    let base = ModelParams::default();
    let mut zero = base.clone();
    zero.friction.pair.kt_ratio = 1.0;
    zero.friction.wall.gt_ratio = 3.0;
    let mut a = sim(system(16.0, &discs), base);
    let mut b = sim(system(16.0, &discs), zero);
    assert!(b.friction.is_none());
    a.run(3000).unwrap();
    b.run(3000).unwrap();
    for i in 0..discs.len() {
        assert_eq!(
            a.sys.particles.x[i].to_bits(),
            b.sys.particles.x[i].to_bits()
        );
        assert_eq!(
            a.sys.particles.vy[i].to_bits(),
            b.sys.particles.vy[i].to_bits()
        );
    }
}

/// A frictional pile settles and stays put: after settling, the largest particle
/// displacement per 1e5-step window shrinks (settling) instead of staying steady
/// (creep).
#[test]
fn frictional_pile_at_rest_does_not_creep() {
    let mut discs = Vec::new();
    for j in 0..8 {
        for i in 0..10 {
            let d = if (i + j) % 3 == 0 { 1.4 } else { 1.0 };
            discs.push((
                d,
                [
                    -7.0 + 1.45 * i as f64 + 0.3 * (j % 2) as f64,
                    -8.3 + 1.45 * j as f64,
                ],
                [0.0, 0.0],
            ));
        }
    }
    let model = ModelParams {
        friction: FrictionModel::uniform(0.5),
        ..Default::default()
    };
    let mut sm = sim(system(18.0, &discs), model);
    sm.run(100_000).unwrap(); // settle
    let mut drifts = Vec::new();
    for _ in 0..3 {
        let before: Vec<[f64; 2]> = (0..discs.len())
            .map(|i| [sm.sys.particles.x[i], sm.sys.particles.y[i]])
            .collect();
        sm.run(100_000).unwrap();
        let p = &sm.sys.particles;
        drifts.push(
            (0..discs.len())
                .map(|i| (p.x[i] - before[i][0]).hypot(p.y[i] - before[i][1]))
                .fold(0.0, f64::max),
        );
    }
    eprintln!("largest drift per 1e5-step window after settling: {drifts:?}");
    assert!(
        drifts[2] < 0.5 * drifts[0] || drifts[2] < 1e-4,
        "creep: drifts per window {drifts:?}"
    );
}

/// The cruiser (about 13 grain diameters across here) resting in a settled
/// frictional packing (mu = 0.5) does not creep. Velocity-Verlet half-step
/// velocities are known to give spurious creep of large bodies under static
/// friction; what we see instead is a decaying vertical oscillation on the
/// undamped walls (measured per 1e5-step window: 0.12, 0.033, 0.014, 0.0052,
/// 0.0011, then 3e-4 to 6e-4 d_s with alternating sign). Stated bound: from the
/// sixth window on (after 5e5 steps), at most 1e-3 d_s per 1e5 steps, and a net
/// displacement over those 3e5 steps below 1e-3 d_s: 1 % of one ejection's gain
/// at this mu (0.11 d_s, `validation/friction`).
#[test]
fn cruiser_at_rest_in_a_frictional_packing_does_not_creep() {
    use cruiser::engine::detection::Backend;
    use cruiser::io::scenario::Scenario;
    let mut sc = Scenario::load(std::path::Path::new("validation/friction/mu0.5.toml")).unwrap();
    sc.backend = Backend::Native;
    let (sys, rep) = cruiser::protocol::prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
    assert!(rep.relax.converged);
    let mut sm = cruiser::protocol::simulation(&sc, sys).unwrap();
    let mut drifts = Vec::new();
    let mut pos = vec![sm.sys.cruiser.as_ref().unwrap().pos];
    for _ in 0..8 {
        let c0 = sm.sys.cruiser.as_ref().unwrap().pos;
        sm.run(100_000).unwrap();
        let c1 = sm.sys.cruiser.as_ref().unwrap().pos;
        drifts.push((c1[0] - c0[0]).hypot(c1[1] - c0[1]));
        pos.push(c1);
    }
    eprintln!("cruiser drift per 1e5-step window at rest: {drifts:?}");
    for (w, d) in drifts.iter().enumerate().skip(5) {
        assert!(
            *d < 1e-3,
            "window {w}: cruiser drift {d} d_s (all: {drifts:?})"
        );
    }
    let net = (pos[8][0] - pos[5][0]).hypot(pos[8][1] - pos[5][1]);
    assert!(net < 1e-3, "net drift over the last 3e5 steps {net} d_s");
    // The drift decays: the last window is far below the first.
    assert!(drifts[7] < 0.05 * drifts[0], "{drifts:?}");
}

/// A frictional run carries spins and tangential histories from one ejection to
/// the next (`friction_NNN.csv` beside the state), and a run stopped after one
/// ejection and resumed gives byte-identical results to an uninterrupted one.
#[test]
fn frictional_run_carries_its_state_and_resumes_identically() {
    use cruiser::engine::detection::Backend;
    use cruiser::io::scenario::Scenario;
    use cruiser::protocol::campaign::{run_campaign, CampaignOptions};
    let mut sc = Scenario::load(std::path::Path::new("validation/friction/mu0.5.toml")).unwrap();
    sc.backend = Backend::Native;
    sc.protocol.configurations = 1;
    sc.protocol.ejections = 3;
    sc.protocol.check_interval = 50.0;
    let opt = |d: &std::path::Path| CampaignOptions {
        out: d.to_path_buf(),
        threads: 1,
        shard: None,
        progress: false,
    };
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    run_campaign(&sc, &opt(a.path())).unwrap();
    assert!(
        a.path().join("prepared/config_000.friction.csv").exists(),
        "the settled packing's friction state is saved for the first ejection"
    );
    let run = a.path().join("runs/c000_d0.5");
    let fr = std::fs::read_to_string(run.join("friction_003.csv")).unwrap();
    assert!(
        fr.lines().any(|l| l.starts_with("pair,")),
        "tangential histories are saved"
    );
    assert!(
        fr.lines()
            .filter(|l| l.starts_with("omega,"))
            .any(|l| l.split(',').nth(3) != Some("0")),
        "spins are saved"
    );
    // The same campaign, stopped after one ejection, then resumed.
    let mut one = sc.clone();
    one.protocol.ejections = 1;
    run_campaign(&one, &opt(b.path())).unwrap();
    run_campaign(&sc, &opt(b.path())).unwrap();
    for n in 1..=3 {
        let f = format!("runs/c000_d0.5/ejection_{n:03}.csv");
        assert_eq!(
            std::fs::read_to_string(a.path().join(&f)).unwrap(),
            std::fs::read_to_string(b.path().join(&f)).unwrap(),
            "{f}"
        );
    }
}

/// The saved friction state restores: a fresh simulation of the same state with
/// the saved spins and histories writes the same text back, and follows the
/// original far more closely than one that dropped them.
#[test]
fn friction_state_round_trips_through_its_text() {
    let discs: Vec<(f64, [f64; 2], [f64; 2])> = (0..40)
        .map(|k| {
            let (i, j) = ((k % 8) as f64, (k / 8) as f64);
            (
                1.0 + 0.4 * (k % 2) as f64,
                [-5.0 + 1.2 * i, -6.5 + 1.2 * j],
                [0.02 * ((k % 5) as f64 - 2.0), 0.0],
            )
        })
        .collect();
    let model = ModelParams {
        friction: FrictionModel::uniform(0.5),
        ..Default::default()
    };
    let mut a = sim(system(14.0, &discs), model.clone());
    a.run(20_000).unwrap(); // fall into a pile: many sticking contacts
    let text = a.friction_csv().unwrap();
    assert!(text.lines().filter(|l| l.starts_with("pair,")).count() > 5);
    let mut b = sim(a.sys.clone(), model.clone());
    b.restore_friction(&text).unwrap();
    // The same lines; their order follows each simulation's candidate list.
    let sorted = |t: &str| {
        let mut v: Vec<String> = t.lines().map(str::to_string).collect();
        v.sort();
        v
    };
    assert_eq!(sorted(&b.friction_csv().unwrap()), sorted(&text));
    // Control: the same state with the friction state dropped.
    let mut c = sim(a.sys.clone(), model);
    a.run(500).unwrap();
    b.run(500).unwrap();
    c.run(500).unwrap();
    let gap = |u: &Simulation, v: &Simulation| {
        (0..discs.len())
            .map(|i| {
                (u.sys.particles.x[i] - v.sys.particles.x[i])
                    .hypot(u.sys.particles.y[i] - v.sys.particles.y[i])
            })
            .fold(0.0, f64::max)
    };
    let (restored, dropped) = (gap(&a, &b), gap(&a, &c));
    eprintln!("after 500 steps: restored state {restored:e}, dropped state {dropped:e}");
    // Restarting a simulation recomputes the forces (with the stored histories)
    // with full-step instead of half-step damping velocities and re-detects in
    // another order, so the two agree closely but not bitwise (measured: 3.0e-7
    // against 0.12 when dropped; 4e-6 when the restart still advanced the
    // histories once more).
    assert!(restored < 1e-5 * dropped, "{restored} vs {dropped}");
}
