//! Protocol step 5: the ejection. Every particle whose centre lies in the pocket
//! is moved by `-(R + delta) e`, into the rear half of the cruiser's body, from
//! where the body spring ejects it. The pocket is the indentation's, of any shape
//! ([`crate::model::cruiser::Cruiser::in_pocket`]); scenario validation refuses a
//! `delta` that would land part of it outside the rear half
//! ([`crate::model::cruiser::Cruiser::validate_shift`]). The option [`ShiftLanding::FirstFree`] moves a
//! grain that would land on another further along `-e`, to the first free spot.

use crate::io::scenario::ShiftLanding;
use crate::model::particles::Particles;
use crate::model::system::System;

/// Storage indices of the particles whose centres are in the pocket.
pub fn pocketed(sys: &System) -> Vec<usize> {
    let Some(c) = &sys.cruiser else {
        return Vec::new();
    };
    let p = &sys.particles;
    (0..p.len())
        .filter(|&i| c.in_pocket([p.x[i], p.y[i]]))
        .collect()
}

/// Shift the pocketed particles by `-(R + delta) e`; returns their ids.
/// The caller must tell the simulation that positions changed.
pub fn shift_pocketed(sys: &mut System, delta: f64) -> Vec<u64> {
    shift_pocketed_with(sys, delta, ShiftLanding::Fixed)
}

/// Shift the pocketed particles by the rule `landing` (see [`ShiftLanding`]);
/// returns their ids, in storage order. With [`ShiftLanding::Fixed`] this is
/// MODEL.md's shift by `-(R + delta) e`.
pub fn shift_pocketed_with(sys: &mut System, delta: f64, landing: ShiftLanding) -> Vec<u64> {
    let idx = pocketed(sys);
    let Some(c) = &sys.cruiser else {
        return Vec::new();
    };
    let s = c.radius + delta;
    let (ex, ey) = (c.heading[0], c.heading[1]);
    match landing {
        ShiftLanding::Fixed => {
            let p = &mut sys.particles;
            for &i in &idx {
                p.x[i] -= s * ex;
                p.y[i] -= s * ey;
            }
        }
        ShiftLanding::FirstFree => {
            // One grain after the other, each against every grain where it is now
            // (the ones shifted before it included).
            for &i in &idx {
                let p = &sys.particles;
                let t = first_free(p, i, [p.x[i], p.y[i]], [-ex, -ey], s);
                let p = &mut sys.particles;
                p.x[i] -= t * ex;
                p.y[i] -= t * ey;
            }
        }
    }
    let p = &sys.particles;
    idx.iter().map(|&i| p.id[i]).collect()
}

/// The smallest `t >= t0` at which particle `i`, moved from `from` by `t` along the
/// unit vector `dir`, overlaps no other particle (touching, `r = d_ij`, counts as
/// free; the answer is nudged 1e-12 past it). Each other particle `j` blocks the open interval of `t` where
/// `|from + t dir - x_j| < d_ij`; the answer is the first point not inside any.
pub fn first_free(p: &Particles, i: usize, from: [f64; 2], dir: [f64; 2], t0: f64) -> f64 {
    let mut blocked: Vec<(f64, f64)> = Vec::new();
    for j in 0..p.len() {
        if j == i {
            continue;
        }
        // |a + t dir|^2 < d^2 with a = from - x_j: t^2 + 2 (a.dir) t + |a|^2 - d^2 < 0.
        let a = [from[0] - p.x[j], from[1] - p.y[j]];
        let dij = 0.5 * (p.d[i] + p.d[j]);
        let b = a[0] * dir[0] + a[1] * dir[1];
        let disc = b * b - (a[0] * a[0] + a[1] * a[1] - dij * dij);
        if disc > 0.0 {
            let r = disc.sqrt();
            blocked.push((-b - r, -b + r));
        }
    }
    blocked.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut t = t0;
    for (lo, hi) in blocked {
        if lo < t && t < hi {
            // Just past touching, so rounding never leaves a 1e-16 overlap.
            t = hi + 1e-12 * (1.0 + hi.abs());
        }
    }
    t
}

/// How many of the particles `idx` overlap another particle (a shifted grain that
/// landed on a grain already in the body, or on another shifted grain).
pub fn landed_on_grains(sys: &System, idx: &[usize]) -> usize {
    let p = &sys.particles;
    idx.iter()
        .filter(|&&i| {
            (0..p.len()).any(|j| {
                j != i && {
                    let dij = 0.5 * (p.d[i] + p.d[j]);
                    (p.x[i] - p.x[j]).powi(2) + (p.y[i] - p.y[j]).powi(2) < dij * dij
                }
            })
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::scenario::ShiftLanding;
    use crate::model::cruiser::{Cruiser, Notch};
    use crate::model::particles::Particles;
    use crate::model::walls::SimBox;

    #[test]
    fn pocket_and_shift_for_all_three_headings() {
        for (start, e) in [
            ([-15.0, 0.0], [1.0, 0.0]),
            ([0.0, -15.0], [0.0, 1.0]),
            ([0.0, 15.0], [0.0, -1.0]),
        ] {
            let c = Cruiser::new(start, 7.56, e, Notch::default());
            let mut p = Particles::default();
            let at = |u: f64, w: f64| {
                [
                    start[0] + u * e[0] - w * e[1],
                    start[1] + u * e[1] + w * e[0],
                ]
            };
            p.push(1, 1.0, 1.0, at(6.8, 0.3), [0.0; 2]); // in the pocket
            p.push(2, 1.4, 1.96, at(7.56, -1.0), [0.0; 2]); // pocket corner (closed)
            p.push(3, 1.0, 1.0, at(8.2, 0.0), [0.0; 2]); // ahead of the notch
            p.push(4, 1.0, 1.0, at(6.8, 1.2), [0.0; 2]); // beside the notch
            let mut sys = System {
                sim_box: SimBox::new(75.6),
                particles: p,
                cruiser: Some(c),
                time: 0.0,
            };
            assert_eq!(pocketed(&sys), vec![0, 1]);
            let before = (sys.particles.x[0], sys.particles.y[0]);
            let ids = shift_pocketed(&mut sys, 0.5);
            assert_eq!(ids, vec![1, 2]);
            let moved = (sys.particles.x[0] - before.0, sys.particles.y[0] - before.1);
            assert!((moved.0 + 8.06 * e[0]).abs() < 1e-12 && (moved.1 + 8.06 * e[1]).abs() < 1e-12);
            // Now in the rear half: u = 6.8 - 8.06 < 0.
            let cr = sys.cruiser.as_ref().unwrap();
            let (u, _) = cr.frame([sys.particles.x[0], sys.particles.y[0]]);
            assert!((u - (6.8 - 8.06)).abs() < 1e-12);
            assert!(pocketed(&sys).is_empty());
            assert_eq!(sys.particles.x[2], at(8.2, 0.0)[0]);
        }
    }

    #[test]
    fn first_free_landing_stops_where_no_grain_is_overlapped() {
        let c = Cruiser::new([0.0, 0.0], 7.56, [1.0, 0.0], Notch::default());
        let mut p = Particles::default();
        p.push(1, 1.0, 1.0, [6.6, 0.0], [0.0; 2]); // pocketed
                                                   // Where the fixed shift puts it (u = 6.6 - 8.06 = -1.46), two grains in a row
                                                   // along -e: the first free spot is past both.
        p.push(2, 1.4, 1.96, [-1.5, 0.1], [0.0; 2]);
        p.push(3, 1.0, 1.0, [-2.6, -0.2], [0.0; 2]);
        p.push(4, 1.0, 1.0, [-1.4, 3.0], [0.0; 2]); // off the line: never in the way
        let sys = System {
            sim_box: SimBox::new(75.6),
            particles: p,
            cruiser: Some(c),
            time: 0.0,
        };
        let mut fixed = sys.clone();
        shift_pocketed_with(&mut fixed, 0.5, ShiftLanding::Fixed);
        assert_eq!(landed_on_grains(&fixed, &[0]), 1);
        assert!((fixed.particles.x[0] - (6.6 - 8.06)).abs() < 1e-12);
        let mut free = sys.clone();
        let ids = shift_pocketed_with(&mut free, 0.5, ShiftLanding::FirstFree);
        assert_eq!(ids, vec![1]);
        assert_eq!(landed_on_grains(&free, &[0]), 0);
        let q = &free.particles;
        // It moved on along -e only, to exactly touching grain 3 (the last blocker).
        assert_eq!(q.y[0], 0.0);
        let dist3 = (q.x[0] - q.x[2]).hypot(q.y[0] - q.y[2]);
        assert!(
            (dist3 - 1.0).abs() < 1e-9 && dist3 >= 1.0,
            "touches grain 3: {dist3}"
        );
        assert!(q.x[0] < -2.6);
        // With nothing in the way the two rules agree.
        let mut alone = sys.clone();
        alone.particles.retain(|i| i == 0 || i == 3);
        let mut a2 = alone.clone();
        shift_pocketed_with(&mut alone, 2.0, ShiftLanding::Fixed);
        shift_pocketed_with(&mut a2, 2.0, ShiftLanding::FirstFree);
        assert_eq!(alone.particles.x[0].to_bits(), a2.particles.x[0].to_bits());
    }
}
