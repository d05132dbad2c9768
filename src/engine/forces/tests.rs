//! The fast path against the law loop, bit for bit: the fused pass and kernels,
//! portable and AVX2, one thread and two.

use super::fast_pass::{forces_only, forces_only_prepared};
use super::kick_drift::{kick_drift_pass, kick_drift_scalar};
use super::law_loop::{accumulate, LawContext};
use super::pair_table::{pair_kernel, Kernel, PairTable, Portable, F2};
use super::sinks::SumSink;
use crate::engine::candidates::Candidates;
use crate::engine::detection::detector::{Detector, Moved};
use crate::engine::detection::native::VerletList;
use crate::engine::team::Team;
use crate::model::cruiser::{Cruiser, Notch};
use crate::model::params::ModelParams;
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::walls::SimBox;
use rand::{Rng, SeedableRng};

/// Dense random discs (deep overlaps, some coincident centres) around a cruiser.
fn random_system(seed: u64) -> System {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut p = Particles::default();
    for k in 0..1500u64 {
        let d = if k % 2 == 0 { 1.0 } else { 1.4 };
        let pos = [rng.random_range(-19.9..19.9), rng.random_range(-19.9..19.9)];
        let vel = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
        p.push(k, d, d * d, pos, vel);
    }
    // Coincident centres exercise the r = 0 choice.
    p.x[1] = p.x[0];
    p.y[1] = p.y[0];
    let c = Cruiser::new([0.0, -5.0], 7.56, [0.0, 1.0], Notch::default());
    System {
        sim_box: SimBox::new(40.0),
        particles: p,
        cruiser: Some(c),
        time: 0.0,
    }
}

#[test]
fn fast_kernel_is_bit_identical_to_accumulate() {
    for seed in 0..4 {
        let sys = random_system(seed);
        let n = sys.particles.len();
        let mut cand = Candidates::default();
        VerletList::new(0.3).update(&sys, &mut cand);
        // Tilted gravity (an option) takes the portable path.
        for (g, tilt) in [(1e-3, 0.0), (0.0, 0.0), (1e-3, 20.0)] {
            let model = ModelParams {
                gravity: g,
                gravity_tilt: tilt,
                ..ModelParams::default()
            };
            let ctx = LawContext::new(&model);
            let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
            let mut sink = SumSink::<false>::new(&mut ax, &mut ay);
            accumulate(&sys, &cand, &ctx, &mut sink);
            let fc = sink.fc;
            let mut t = PairTable::default();
            t.build(&cand, &sys.particles.d, ctx.eps);
            // Garbage in the output arrays must not matter.
            let (mut bx, mut by) = (vec![7.0; n], vec![-3.0; n]);
            let fc2 = forces_only(&sys, &cand, &mut t, &ctx, &mut bx, &mut by);
            for i in 0..n {
                assert_eq!(ax[i].to_bits(), bx[i].to_bits(), "fx {i} seed {seed}");
                assert_eq!(ay[i].to_bits(), by[i].to_bits(), "fy {i} seed {seed}");
            }
            assert_eq!(fc[0].to_bits(), fc2[0].to_bits());
            assert_eq!(fc[1].to_bits(), fc2[1].to_bits());
        }
    }
}

fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[test]
fn fused_drift_pass_is_bit_identical_to_the_scalar_one() {
    for pending in [false, true] {
        for n in [1499, 1500] {
            let full = random_system(3).particles;
            let mut p = Particles::default();
            for i in 0..n {
                let (pos, vel) = ([full.x[i], full.y[i]], [full.vx[i], full.vy[i]]);
                p.push(full.id[i], full.d[i], full.m[i], pos, vel);
            }
            let p0 = {
                let p = &mut p;
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
                for i in 0..n {
                    p.fx[i] = rng.random_range(-1.0..1.0);
                    p.fy[i] = rng.random_range(-1.0..1.0);
                }
                p.clone()
            };
            // References with a NaN, a tie for the largest, and an exact zero.
            let mut rx: Vec<f64> = p0.x.iter().map(|v| v - 0.01).collect();
            let mut ry = p0.y.clone();
            rx[7] = f64::NAN;
            rx[9] = p0.x[9] - 0.5;
            rx[11] = p0.x[11] - 0.5;
            ry[11] = p0.y[11];
            let (mut a, mut b) = (p0.clone(), p0.clone());
            let mut t = PairTable::default();
            // A kept-pairs reference (of an empty list): the second summary, the
            // detector's moved by 0.02 in y.
            let none = Candidates::default();
            t.build(&none, &p0.d, 1.0);
            let ky: Vec<f64> = ry.iter().map(|v| v + 0.02).collect();
            t.filter_kept(&none, &rx, &ky, 0.05);
            // Forces read from the accumulators (garbage in `a.fx`) when on AVX2.
            let in_acc = pending && cfg!(target_arch = "x86_64") && avx2();
            if in_acc {
                t.acc = (0..n).map(|i| F2([p0.fx[i], p0.fy[i]])).collect();
                a.fx.fill(f64::NAN);
                a.fy.fill(f64::NAN);
            }
            let (ready, ma, mk) = kick_drift_pass(
                &mut a,
                0.05,
                0.1,
                1e-3,
                pending,
                in_acc,
                &mut t,
                Some((&rx, &ry)),
                None,
            );
            if in_acc {
                (a.fx, a.fy) = (p0.fx.clone(), p0.fy.clone());
            }
            let mb = kick_drift_scalar(&mut b, 0.05, 0.1, pending, Some((&rx, &ry)));
            assert_eq!(
                ma.map(|m| (m.m1.to_bits(), m.m2.to_bits())),
                mb.map(|m| (m.m1.to_bits(), m.m2.to_bits()))
            );
            if ready {
                // The AVX2 pass also summarised against the kept pairs' reference.
                let of = Moved::of(&b.x, &b.y, &rx, &ky);
                let mk = mk.expect("a summary against the kept reference");
                assert_eq!(
                    (mk.m1.to_bits(), mk.m2.to_bits()),
                    (of.m1.to_bits(), of.m2.to_bits())
                );
                assert_ne!(mk, mb.unwrap());
            }
            for (u, v) in [(&a.x, &b.x), (&a.y, &b.y), (&a.vx, &b.vx), (&a.vy, &b.vy)] {
                assert!(u.iter().zip(v).all(|(u, v)| u.to_bits() == v.to_bits()));
            }
            if ready {
                // The rows and accumulators are those `load_rows` makes.
                let (rows, acc) = (t.rows.clone(), t.acc.clone());
                let mut u = PairTable::default();
                let ctx = LawContext::new(&ModelParams {
                    gravity: 1e-3,
                    ..ModelParams::default()
                });
                let sys2 = System {
                    particles: a.clone(),
                    ..random_system(3)
                };
                let cand = Candidates::default();
                u.build(&cand, &sys2.particles.d, ctx.eps);
                let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
                forces_only(&sys2, &cand, &mut u, &ctx, &mut fx, &mut fy);
                assert_eq!(rows, u.rows);
                assert_eq!(
                    acc.iter()
                        .map(|f| f.0.map(f64::to_bits))
                        .collect::<Vec<_>>(),
                    u.acc
                        .iter()
                        .map(|f| f.0.map(f64::to_bits))
                        .collect::<Vec<_>>()
                );
            }
        }
    }
}

#[test]
fn portable_and_avx2_kernels_agree_bit_for_bit() {
    // Pairs only (no gravity, walls or cruiser): the portable kernel against
    // `forces_only`, which takes the AVX2 row kernel where available.
    let mut sys = random_system(11);
    sys.cruiser = None;
    let n = sys.particles.len();
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(&sys, &mut cand);
    cand.walls.clear();
    let ctx = LawContext::new(&ModelParams {
        gravity: 0.0,
        damping: 0.5,
        ..ModelParams::default()
    });
    let mut t = PairTable::default();
    t.build(&cand, &sys.particles.d, ctx.eps);
    let p = &sys.particles;
    let k = Kernel {
        pairs: &cand.pairs,
        dij: &t.dij,
        kij: &t.k,
        x: &p.x,
        y: &p.y,
        vx: &p.vx,
        vy: &p.vy,
        b: ctx.b,
    };
    let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
    let _ = pair_kernel::<false, Portable>(&k, &mut ax, &mut ay);
    let (mut bx, mut by) = (vec![0.0; n], vec![0.0; n]);
    forces_only(&sys, &cand, &mut t, &ctx, &mut bx, &mut by);
    for i in 0..n {
        assert_eq!(ax[i].to_bits(), bx[i].to_bits(), "fx {i}");
        assert_eq!(ay[i].to_bits(), by[i].to_bits(), "fy {i}");
    }
}

/// The fast pass on `sys` with `cand` on one thread or on two (a helper thread
/// for the [`Team`]): the forces, the cruiser's and the tally.
fn fast_pass_on(
    sys: &System,
    cand: &Candidates,
    ctx: &LawContext,
    threads: usize,
    keep_in_acc: bool,
) -> (Vec<f64>, Vec<f64>, [f64; 2], f64, bool) {
    let n = sys.particles.len();
    let team = Team::new();
    std::thread::scope(|s| {
        if threads > 1 {
            s.spawn(|| team.help());
        }
        let team_ = (threads > 1).then_some(&team);
        let mut t = PairTable::default();
        t.build(cand, &sys.particles.d, ctx.eps);
        let (mut fx, mut fy) = (vec![7.0; n], vec![-3.0; n]);
        let out = forces_only_prepared(
            sys,
            cand,
            &mut t,
            ctx,
            &mut fx,
            &mut fy,
            false,
            keep_in_acc,
            true,
            false,
            team_,
        );
        if keep_in_acc {
            // Read back through the next drift pass's view of the accumulators.
            super::avx2::unpack_all(&t, &mut fx, &mut fy, None);
        }
        team.finish();
        // A two-thread pass leaves its pair power pending, to come with the
        // next pass or a flush.
        let (late, deferred) = t.late_tally();
        assert!(late.is_none(), "no pass before this one");
        assert_eq!(deferred, threads > 1 && avx2());
        let power = if deferred {
            assert_eq!(out.power_pair, 0.0);
            super::fast_pass::flush_tally(&mut t).expect("the pending pass")
        } else {
            out.power_pair
        };
        assert!(
            super::fast_pass::flush_tally(&mut t).is_none(),
            "flushed once"
        );
        (fx, fy, out.fc, power, t.split_forces)
    })
}

#[test]
fn two_thread_pass_is_bit_identical_to_one_thread() {
    // The paper's size and a large one, random storage order (nothing sorted):
    // forces, the cruiser's force and the dissipation tally to the bit.
    if !avx2() {
        return;
    }
    for (seed, n_target) in [(21, 4000usize), (22, 60_000)] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let side = (n_target as f64 * 1.2 / 0.833).sqrt() * 1.1;
        let h = 0.5 * side - 1.0;
        let mut p = Particles::default();
        for k in 0..n_target as u64 {
            let d = if k % 2 == 0 { 1.0 } else { 1.4 };
            let pos = [rng.random_range(-h..h), rng.random_range(-h..h)];
            let vel = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
            p.push(k, d, d * d, pos, vel);
        }
        let c = Cruiser::new([0.0, -0.2 * side], 0.1 * side, [0.0, 1.0], Notch::default());
        let (x, y) = (p.x.clone(), p.y.clone());
        p.retain(|i| (x[i] - c.pos[0]).hypot(y[i] - c.pos[1]) > c.radius - 1.0);
        let sys = System {
            sim_box: SimBox::new(side),
            particles: p,
            cruiser: Some(c),
            time: 0.0,
        };
        let mut cand = Candidates::default();
        VerletList::new(0.3).update(&sys, &mut cand);
        let ctx = LawContext::new(&ModelParams::default());
        for keep in [false, true] {
            let (ax, ay, afc, apw, asplit) = fast_pass_on(&sys, &cand, &ctx, 1, keep);
            let (bx, by, bfc, bpw, bsplit) = fast_pass_on(&sys, &cand, &ctx, 2, keep);
            assert!(!asplit && bsplit, "the second pass must be the split one");
            assert!(apw > 0.0);
            assert_eq!(apw.to_bits(), bpw.to_bits(), "tally, n {n_target}");
            assert_eq!(afc.map(f64::to_bits), bfc.map(f64::to_bits));
            for i in 0..ax.len() {
                assert_eq!(ax[i].to_bits(), bx[i].to_bits(), "fx {i}, n {n_target}");
                assert_eq!(ay[i].to_bits(), by[i].to_bits(), "fy {i}, n {n_target}");
            }
            // And both are the law loop's.
            let (mut cx, mut cy) = (vec![0.0; ax.len()], vec![0.0; ax.len()]);
            let mut sink = SumSink::<false>::new(&mut cx, &mut cy);
            accumulate(&sys, &cand, &ctx, &mut sink);
            assert!(cx.iter().zip(&ax).all(|(u, v)| u.to_bits() == v.to_bits()));
        }
    }
}

#[test]
fn a_filtering_pass_keeps_what_the_scalar_filter_keeps() {
    // The pass that filters the kept pairs marks them in the kernel, on one
    // thread or on two (each its part, merged): the same list as the scalar
    // filter, in list order; a strict subset of the candidates holding every
    // touching pair.
    if !avx2() {
        return;
    }
    let sys = random_system(6);
    let (x, y) = (&sys.particles.x, &sys.particles.y);
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(&sys, &mut cand);
    let ctx = LawContext::new(&ModelParams::default());
    let skin = 0.05;
    let mut oracle = PairTable::default();
    oracle.build(&cand, &sys.particles.d, ctx.eps);
    oracle.filter_kept(&cand, x, y, skin);
    let kept = &oracle.kept;
    assert!(kept.at.len() < cand.pairs.len() && !kept.at.is_empty());
    assert!(kept.at.windows(2).all(|w| w[0] < w[1]));
    let touching = cand.pairs.iter().filter(|&&[i, j]| {
        let (i, j) = (i as usize, j as usize);
        let d = 0.5 * (sys.particles.d[i] + sys.particles.d[j]);
        (x[i] - x[j]).hypot(y[i] - y[j]) < d
    });
    let (listed, near) = (cand.pairs.len(), kept.at.len());
    assert!(touching.count() < near, "{near} kept of {listed}");
    for threads in [1, 2] {
        let team = Team::new();
        let t = std::thread::scope(|s| {
            if threads > 1 {
                s.spawn(|| team.help());
            }
            let mut t = PairTable::default();
            t.build(&cand, &sys.particles.d, ctx.eps);
            assert!(t.arm_kept(&cand, x.len(), skin, None), "a first filter");
            let n = sys.particles.len();
            let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
            let team_ = (threads > 1).then_some(&team);
            forces_only_prepared(
                &sys, &cand, &mut t, &ctx, &mut fx, &mut fy, false, false, true, false, team_,
            );
            team.finish();
            t
        });
        let mut t = t;
        // Two threads leave the list in their parts until it is needed.
        t.settle_kept();
        let k = &t.kept;
        assert_eq!(k.at, kept.at, "{threads} thread(s)");
        assert_eq!(k.pairs, kept.pairs);
        assert_eq!(k.dij, kept.dij);
        assert_eq!(k.k, kept.k);
        assert_eq!((&k.ref_x, &k.ref_y), (x, y));
        assert_eq!(t.kept_reference().map(|r| r.0.len()), Some(x.len()));
    }
}

#[test]
fn split_owners_balance_the_pairs() {
    let sys = random_system(4);
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(&sys, &mut cand);
    let mut t = PairTable::default();
    t.build(&cand, &sys.particles.d, 1.0);
    t.split_for_two(&cand, &sys.particles.x, &sys.particles.y, None);
    let two = t.two.as_ref().unwrap();
    let n = sys.particles.len();
    let ones = two.owner.iter().filter(|&&o| o != 0).count();
    assert!(ones.abs_diff(n - ones) <= 2, "{ones} of {n}");
    let [k0, k1] = two.kernel_parts();
    let (p0, p1) = (k0.pairs.len(), k1.pairs.len());
    let m = cand.pairs.len();
    // Every pair in the part of each thread owning one of its particles, in
    // list order; few in both.
    assert!(p0 + p1 >= m && p0 + p1 < m + m / 10, "{p0} + {p1} of {m}");
    for (t_, part) in two.kernel_parts().into_iter().enumerate() {
        assert!(part.at.windows(2).all(|w| w[0] < w[1]));
        for (k, &[i, j]) in part.at.iter().zip(&part.pairs) {
            assert_eq!(cand.pairs[*k as usize], [i, j]);
            let me = -(t_ as i64);
            assert!(two.owner[i as usize] == me || two.owner[j as usize] == me);
        }
    }
    // Made on two threads, each its own part: the same parts.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut u = PairTable::default();
    u.build(&cand, &sys.particles.d, 1.0);
    pool.install(|| {
        crate::engine::team::Team::with_helper(|team| {
            u.split_for_two(&cand, &sys.particles.x, &sys.particles.y, Some(team))
        })
    });
    assert_eq!(u.two, t.two, "the parts made on two threads differ");
}

/// The dissipated power the law loop sums, by brute force over every pair and
/// notch contact: `b (v_ij . n)^2` and `b_C (v_iC . n)^2`, from the geometry alone.
fn power_by_hand(sys: &System, ctx: &LawContext) -> [f64; 2] {
    let p = &sys.particles;
    let mut pair = 0.0;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let (dx, dy) = (p.x[i] - p.x[j], p.y[i] - p.y[j]);
            let r = dx.hypot(dy);
            let dij = 0.5 * (p.d[i] + p.d[j]);
            if r < dij {
                // MODEL's choice at r = 0: n = +x.
                let n = if r > 0.0 {
                    [dx / r, dy / r]
                } else {
                    [1.0, 0.0]
                };
                let vn = (p.vx[i] - p.vx[j]) * n[0] + (p.vy[i] - p.vy[j]) * n[1];
                pair += ctx.b * vn * vn;
            }
        }
    }
    let mut notch = 0.0;
    if let Some(c) = &sys.cruiser {
        for i in 0..p.len() {
            if !c.in_channel([p.x[i], p.y[i]]) {
                continue;
            }
            for s in c.notch_segments() {
                let o = s.offset_to([p.x[i], p.y[i]]);
                let h = o[0].hypot(o[1]);
                if 2.0 * h < p.d[i] && h > 0.0 {
                    let vn = ((p.vx[i] - c.vel[0]) * o[0] + (p.vy[i] - c.vel[1]) * o[1]) / h;
                    notch += ctx.b_notch * vn * vn;
                }
            }
        }
    }
    [pair, notch]
}

#[test]
fn dissipation_tally_of_every_path_matches_the_dashpot_law() {
    for seed in 0..3 {
        let mut sys = random_system(seed);
        // A few grains in the notch, moving against the cruiser.
        let c = sys.cruiser.clone().unwrap();
        for (k, w) in [-0.5, 0.0, 0.6].into_iter().enumerate() {
            sys.particles.x[100 + k] = c.pos[0] + w;
            sys.particles.y[100 + k] = c.pos[1] + c.radius - 0.6;
            sys.particles.vy[100 + k] = -0.2;
        }
        let n = sys.particles.len();
        let mut cand = Candidates::default();
        VerletList::new(0.3).update(&sys, &mut cand);
        let ctx = LawContext::new(&ModelParams::default());
        let want = power_by_hand(&sys, &ctx);
        assert!(want[0] > 0.0 && want[1] > 0.0, "both dashpots must act");
        let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
        let mut sink = SumSink::<false>::new(&mut ax, &mut ay);
        accumulate(&sys, &cand, &ctx, &mut sink);
        let law = [sink.power_pair, sink.power_notch];
        let mut t = PairTable::default();
        t.build(&cand, &sys.particles.d, ctx.eps);
        let (mut bx, mut by) = (vec![0.0; n], vec![0.0; n]);
        let fast = forces_only_prepared(
            &sys, &cand, &mut t, &ctx, &mut bx, &mut by, false, false, true, false, None,
        );
        // The tally never changes the forces.
        assert!(ax.iter().zip(&bx).all(|(a, b)| a.to_bits() == b.to_bits()));
        for (k, got) in [law, [fast.power_pair, fast.power_notch]]
            .into_iter()
            .enumerate()
        {
            for c in 0..2 {
                let rel = (got[c] - want[c]).abs() / want[c];
                assert!(
                    rel < 1e-12,
                    "path {k} term {c}: {} vs {} (seed {seed})",
                    got[c],
                    want[c]
                );
            }
        }
        // Without the tally the pair power is not summed.
        let mut u = PairTable::default();
        u.build(&cand, &sys.particles.d, ctx.eps);
        let off = forces_only_prepared(
            &sys, &cand, &mut u, &ctx, &mut bx, &mut by, false, false, false, false, None,
        );
        assert_eq!(off.power_pair, 0.0);
        // The portable kernel's tally too.
        let p = &sys.particles;
        let k = Kernel {
            pairs: &cand.pairs,
            dij: &t.dij,
            kij: &t.k,
            x: &p.x,
            y: &p.y,
            vx: &p.vx,
            vy: &p.vy,
            b: ctx.b,
        };
        let (mut cx, mut cy) = (vec![0.0; n], vec![0.0; n]);
        let pw = pair_kernel::<true, Portable>(&k, &mut cx, &mut cy);
        assert!((pw - want[0]).abs() < 1e-12 * want[0]);
    }
}

/// `cruiser_force` on one disc is what the law loop gives that disc (body and
/// notch terms, dashpots included for a moving disc) under both notch rules.
#[test]
fn cruiser_force_on_one_disc_is_the_law_loops() {
    use super::law_loop::{cruiser_force, cruiser_region};
    use crate::model::params::NotchRule;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let c = Cruiser::new([0.0, 0.0], 7.56, [1.0, 0.0], Notch::default());
    for rule in [NotchRule::Channel, NotchRule::Continuous] {
        let model = ModelParams {
            notch_rule: rule,
            gravity: 0.0,
            ..ModelParams::default()
        };
        let ctx = LawContext::new(&model);
        let mut touching = 0;
        for k in 0..2000 {
            let d = if k % 2 == 0 { 1.0 } else { 1.4 };
            // Around the cruiser and inside its notch, far from the box walls.
            let pos = [rng.random_range(-9.0..9.0), rng.random_range(-9.0..9.0)];
            let vel = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
            let mut p = Particles::default();
            p.push(0, d, d * d, pos, vel);
            let sys = System {
                sim_box: SimBox::new(40.0),
                particles: p,
                cruiser: Some(c.clone()),
                time: 0.0,
            };
            let mut cand = Candidates::default();
            VerletList::new(0.3).update(&sys, &mut cand);
            let (mut fx, mut fy) = (vec![0.0], vec![0.0]);
            accumulate(
                &sys,
                &cand,
                &ctx,
                &mut SumSink::<false>::new(&mut fx, &mut fy),
            );
            let f = cruiser_force(&c, pos, vel, d, &ctx, cruiser_region(&c, pos, rule));
            let scale = 1e-12 * (1.0 + fx[0].hypot(fy[0]));
            assert!(
                (f[0] - fx[0]).abs() <= scale && (f[1] - fy[0]).abs() <= scale,
                "{rule:?} d {d} at {pos:?} moving {vel:?}: {f:?} vs [{}, {}]",
                fx[0],
                fy[0]
            );
            touching += usize::from(f != [0.0; 2]);
        }
        // Enough of the discs touch the cruiser for the comparison to mean something.
        assert!(touching > 300, "{rule:?}: {touching} touching discs");
    }
}

/// Nine disc pairs (one at list place `deep_at` overlapping 0.3 d, the rest
/// at most 0.009 d), a disc against the right wall and one against the
/// cruiser's rear, each shallow unless `deep` names it.
fn watch_scene(deep_at: Option<usize>, deep: &str) -> (System, Candidates) {
    let mut p = Particles::default();
    for k in 0..9 {
        let o = if deep_at == Some(k) {
            0.3
        } else {
            0.001 * (k + 1) as f64
        };
        let x = -16.0 + 3.5 * k as f64;
        p.push(2 * k as u64, 1.0, 1.0, [x, 10.0], [0.01, 0.0]);
        p.push(
            2 * k as u64 + 1,
            1.0,
            1.0,
            [x + 1.0 - o, 10.0],
            [-0.01, 0.0],
        );
    }
    let c = Cruiser::new([0.0, -10.0], 5.0, [0.0, 1.0], Notch::default());
    let wall_h = if deep == "wall" { 0.2 } else { 0.498 };
    p.push(18, 1.0, 1.0, [20.0 - wall_h, 0.0], [0.0, 0.0]);
    let into = if deep == "cruiser" { 1.0 } else { 0.002 };
    p.push(19, 1.0, 1.0, [0.0, -10.0 - 5.5 + into], [0.0, 0.0]);
    let sys = System {
        sim_box: SimBox::new(40.0),
        particles: p,
        cruiser: Some(c),
        time: 0.0,
    };
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(&sys, &mut cand);
    assert_eq!(cand.pairs.len(), 9, "only the nine pairs are near");
    if let Some(at) = deep_at {
        let q = at as u32;
        let c = cand
            .pairs
            .iter()
            .position(|&pr| pr == [2 * q, 2 * q + 1])
            .unwrap();
        cand.pairs.swap(c, at);
    }
    (sys, cand)
}

#[test]
fn overlap_watch_is_the_law_loops_largest_overlap() {
    // The deepest overlap in the kernel's vector body, in its scalar tail (the
    // ninth pair), at a wall and at the cruiser: the watch must see each.
    let cases = [
        (Some(2), "pair", 0.3),
        (Some(8), "pair", 0.3),
        (None, "wall", 0.6),
        (None, "cruiser", 0.0),
    ];
    for (deep_at, deep, want) in cases {
        let (sys, cand) = watch_scene(deep_at, deep);
        let n = sys.particles.len();
        // Tilted gravity takes the portable path (which watches on the law loop).
        for tilt in [0.0, 20.0] {
            let model = ModelParams {
                gravity_tilt: tilt,
                ..ModelParams::default()
            };
            let ctx = LawContext::new(&model);
            let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
            let mut sink = SumSink::<true>::new(&mut ax, &mut ay);
            accumulate(&sys, &cand, &ctx, &mut sink);
            let law = [sink.max_overlap, sink.max_cruiser_overlap];
            let law_fc = sink.fc;
            match deep {
                "cruiser" => assert!(law[1] > 0.05 && law[1] > law[0], "{law:?}"),
                _ => assert!((law[0] - want).abs() < 1e-12 && law[0] > law[1], "{law:?}"),
            }
            for threads in [1, 2] {
                if threads == 2 && !avx2() {
                    continue;
                }
                let team = Team::new();
                let (fx, fy, out) = std::thread::scope(|s| {
                    if threads > 1 {
                        s.spawn(|| team.help());
                    }
                    let team_ = (threads > 1).then_some(&team);
                    let mut t = PairTable::default();
                    t.build(&cand, &sys.particles.d, ctx.eps);
                    let (mut fx, mut fy) = (vec![7.0; n], vec![-3.0; n]);
                    let out = forces_only_prepared(
                        &sys, &cand, &mut t, &ctx, &mut fx, &mut fy, false, false, false, true,
                        team_,
                    );
                    team.finish();
                    (fx, fy, out)
                });
                let label = format!("deep {deep} at {deep_at:?}, tilt {tilt}, {threads} thread(s)");
                assert_eq!(
                    out.worst.map(f64::to_bits),
                    law.map(f64::to_bits),
                    "{label}"
                );
                assert_eq!(
                    out.fc.map(f64::to_bits),
                    law_fc.map(f64::to_bits),
                    "{label}"
                );
                for i in 0..n {
                    assert_eq!(fx[i].to_bits(), ax[i].to_bits(), "{label}: fx {i}");
                    assert_eq!(fy[i].to_bits(), ay[i].to_bits(), "{label}: fy {i}");
                }
            }
        }
    }
}

#[test]
fn the_sweep_keeps_each_owned_particles_order_and_puts_the_pairs_in_space() {
    use super::pair_table::{sweep_order, Part, Sweep};
    // Discs on a line, stored in order along it (a segment's storage), each
    // paired with its next three; the list sorted by another labelling, as
    // rapier's is by the protocol's index (random in space).
    let n = 400u32;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    let mut label: Vec<u32> = (0..n).collect();
    for k in (1..n as usize).rev() {
        label.swap(k, rng.random_range(0..=k));
    }
    let mut list: Vec<[u32; 2]> = (0..n)
        .flat_map(|i| (1..4).map(move |d| [i, i + d]))
        .filter(|&[_, j]| j < n)
        .collect();
    let lab = |[i, j]: [u32; 2]| {
        let (a, b) = (label[i as usize], label[j as usize]);
        (a.min(b), a.max(b))
    };
    list.sort_by_key(|&p| lab(p));
    let jumps = |pairs: &[[u32; 2]]| -> u64 {
        pairs
            .windows(2)
            .map(|w| (w[0][0].min(w[0][1]) as i64 - w[1][0].min(w[1][1]) as i64).unsigned_abs())
            .sum()
    };
    let mut sweep = Sweep::default();
    for cut in [0, 150, 400] {
        for t in 0..2 {
            let owns = |i: u32| (i >= cut) == (t == 1);
            // The thread's part, as `part_of` makes it: its pairs in list order.
            let mut part = Part::default();
            for (c, &[i, j]) in list.iter().enumerate() {
                if owns(i) || owns(j) {
                    part.pairs.push([i, j]);
                    part.at.push(c as u32);
                    part.dij.push(c as f64);
                    part.kij.push(-(c as f64));
                }
            }
            let before = part.clone();
            sweep_order(&mut part, n as usize, owns, &mut sweep);
            // A permutation, each pair with its own constants.
            let mut a = before.at.clone();
            let mut b = part.at.clone();
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b, "cut {cut}, thread {t}: not a permutation");
            for (q, &c) in part.at.iter().enumerate() {
                assert_eq!(part.pairs[q], list[c as usize]);
                assert_eq!((part.dij[q], part.kij[q]), (c as f64, -(c as f64)));
            }
            // Every owned particle meets its pairs in list order.
            for e in (0..n).filter(|&e| owns(e)) {
                let seq: Vec<u32> = part
                    .at
                    .iter()
                    .zip(&part.pairs)
                    .filter(|(_, p)| p.contains(&e))
                    .map(|(&c, _)| c)
                    .collect();
                assert!(
                    seq.windows(2).all(|w| w[0] < w[1]),
                    "cut {cut}, thread {t}: particle {e} out of order: {seq:?}"
                );
            }
            // And the rows come in order along the line: the jumps between
            // consecutive pairs shrink more than fourfold.
            if part.pairs.len() > 1 {
                let (j0, j1) = (jumps(&before.pairs), jumps(&part.pairs));
                assert!(j1 * 4 < j0, "cut {cut}, thread {t}: jumps {j0} -> {j1}");
            }
        }
    }
    // With no particle owned, nothing waits: a stable sort by the smaller index.
    let mut part = Part {
        pairs: list.clone(),
        at: (0..list.len() as u32).collect(),
        dij: vec![0.0; list.len()],
        kij: vec![0.0; list.len()],
    };
    sweep_order(&mut part, n as usize, |_| false, &mut sweep);
    let mut want: Vec<(u32, u32)> = list
        .iter()
        .enumerate()
        .map(|(c, &[i, j])| (i.min(j), c as u32))
        .collect();
    want.sort();
    assert_eq!(part.at, want.iter().map(|w| w.1).collect::<Vec<_>>());
}

#[cfg(target_arch = "x86_64")]
#[test]
fn the_tally_index_sums_each_listed_pair_once_from_its_owner_in_the_one_thread_order() {
    // A whole list over random owners, a random kept subset split into the
    // two parts (each in a shuffled order, as the sweep reorders them): the
    // index's lane sums must be the one-thread kernel's sum over the whole
    // list, lane `c % 4` in list order then the tail, with the pairs left
    // out adding nothing. The powers a non-owner computed for a cross pair,
    // the gaps and anything else the index must not read are NaN.
    use super::pair_table::{Part, TallyIndex};
    if !avx2() {
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let n = 300;
    let owner: Vec<i64> = (0..n).map(|_| -(rng.random_bool(0.5) as i64)).collect();
    for whole in [0usize, 3, 4, 7, 1001, 4003] {
        let pairs: Vec<[u32; 2]> = (0..whole)
            .map(|_| [rng.random_range(0..n as u32), rng.random_range(0..n as u32)])
            .collect();
        let power: Vec<f64> = (0..whole).map(|_| rng.random_range(0.0..1.0)).collect();
        let listed: Vec<bool> = (0..whole).map(|_| rng.random_bool(0.7)).collect();
        let mut parts = [Part::default(), Part::default()];
        for (k, &[i, j]) in pairs.iter().enumerate() {
            for (t, part) in parts.iter_mut().enumerate() {
                let mine = |q: u32| (owner[q as usize] != 0) == (t == 1);
                if listed[k] && (mine(i) || mine(j)) {
                    part.pairs.push([i, j]);
                    part.at.push(k as u32);
                }
            }
        }
        for part in &mut parts {
            // Shuffle the part (Fisher-Yates), keeping each pair's place.
            for a in (1..part.pairs.len()).rev() {
                let b = rng.random_range(0..=a);
                part.pairs.swap(a, b);
                part.at.swap(a, b);
            }
        }
        let index = TallyIndex::new([&parts[0], &parts[1]], &owner, whole, &mut Vec::new());
        let mut buf = vec![f64::NAN; index.len];
        *buf.last_mut().unwrap() = 0.0;
        for (t, (part, base)) in [(&parts[0], 0), (&parts[1], index.from1)]
            .into_iter()
            .enumerate()
        {
            for (c, (&[i, _], &at)) in part.pairs.iter().zip(&part.at).enumerate() {
                let owns = (owner[i as usize] != 0) == (t == 1);
                buf[base + c] = if owns { power[at as usize] } else { f64::NAN };
            }
        }
        // The one-thread kernel's order.
        let full = whole / 4 * 4;
        let mut lanes = [0.0f64; 4];
        let mut tail = 0.0;
        for k in 0..whole {
            let v = if listed[k] { power[k] } else { 0.0 };
            if k < full {
                lanes[k % 4] += v;
            } else {
                tail += v;
            }
        }
        let want = lanes.iter().sum::<f64>() + tail;
        // SAFETY: AVX2 checked above.
        let got = unsafe { super::avx2::lane_sums(&buf, &index) };
        assert_eq!(
            got.to_bits(),
            want.to_bits(),
            "{whole} pairs: {got} != {want}"
        );
        // Each listed pair once: as many slots as listed pairs, one per lane step.
        let slots = index
            .lanes
            .iter()
            .flatten()
            .filter(|&&s| s as usize + 1 != index.len);
        assert_eq!(
            slots.count() + index.tail.len(),
            listed.iter().filter(|&&l| l).count()
        );
    }
}

#[test]
fn a_two_thread_pass_sums_the_pass_befores_tally_from_its_own_buffer() {
    // Two split passes on one table, the velocities changed in between (the
    // same pairs, other powers): the second returns the first's power, summed
    // while it wrote its own into the other buffer, and the flush gives the
    // second's; each the one-thread pass's to the bit.
    if !avx2() {
        return;
    }
    let mut a = random_system(8);
    for v in a.particles.vx.iter_mut().chain(a.particles.vy.iter_mut()) {
        *v *= 30.0;
    }
    let mut b = a.clone();
    for (k, v) in b.particles.vx.iter_mut().enumerate() {
        *v = if k % 2 == 0 { -*v } else { 2.0 * *v };
    }
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(&a, &mut cand);
    let ctx = LawContext::new(&ModelParams::default());
    let one = |s: &System| fast_pass_on(s, &cand, &ctx, 1, false).3;
    let (pa, pb) = (one(&a), one(&b));
    assert!(pa > 0.0 && pb > 0.0 && pa != pb);
    let n = a.particles.len();
    let team = Team::new();
    std::thread::scope(|sc| {
        sc.spawn(|| team.help());
        let mut t = PairTable::default();
        t.build(&cand, &a.particles.d, ctx.eps);
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        let mut pass = |s: &System, t: &mut PairTable| {
            let out = forces_only_prepared(
                s,
                &cand,
                t,
                &ctx,
                &mut fx,
                &mut fy,
                false,
                false,
                true,
                false,
                Some(&team),
            );
            assert_eq!(out.power_pair, 0.0, "a split pass's power comes late");
            t.late_tally()
        };
        assert_eq!(pass(&a, &mut t), (None, true));
        let (late, deferred) = pass(&b, &mut t);
        assert!(deferred);
        assert_eq!(
            late.map(f64::to_bits),
            Some(pa.to_bits()),
            "the first pass's"
        );
        assert_eq!(
            super::fast_pass::flush_tally(&mut t).map(f64::to_bits),
            Some(pb.to_bits())
        );
        assert_eq!(super::fast_pass::flush_tally(&mut t), None);
        team.finish();
    });
}
