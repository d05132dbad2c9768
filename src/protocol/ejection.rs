//! Protocol step 5: the ejection. Every particle whose centre lies in the pocket
//! is moved by `-(R + delta) e`, into the rear half of the cruiser's body, from
//! where the body spring ejects it. The pocket is the indentation's, of any shape
//! ([`crate::model::cruiser::Cruiser::in_pocket`]); scenario validation refuses a
//! `delta` that would land part of it outside the rear half
//! ([`crate::model::cruiser::Cruiser::validate_shift`]). The option [`ShiftLanding::FirstFree`] moves a
//! grain that would land on another further along `-e`, to the first free spot
//! inside the body and clear of the walls ([`landing_limit`]); [`ShiftLanding::Arc`]
//! turns it about the cruiser's centre, at the fixed landing's distance (so the body
//! stores the same energy), to the nearest free angle in the rear half ([`arc_free`]).

use crate::io::scenario::ShiftLanding;
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::walls::{SimBox, Wall};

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
            // (the ones shifted before it included). The search is bounded by the
            // body's rear rim and the walls; with no free spot before either, the
            // grain keeps MODEL.md's fixed landing (counted in `landed_on_grains`).
            let (centre, radius, sim_box) = (c.pos, c.radius, sys.sim_box);
            for &i in &idx {
                let p = &sys.particles;
                let from = [p.x[i], p.y[i]];
                let dir = [-ex, -ey];
                let t_max = landing_limit(centre, radius, &sim_box, 0.5 * p.d[i], from, dir);
                let t = first_free(p, i, from, dir, s);
                let t = if t <= t_max { t } else { s };
                let p = &mut sys.particles;
                p.x[i] -= t * ex;
                p.y[i] -= t * ey;
            }
        }
        ShiftLanding::Arc => {
            // One grain after the other, as for `FirstFree`. A grain that lands on
            // none keeps the fixed landing's bits (`arc_free` returns them).
            let (centre, sim_box) = (c.pos, sys.sim_box);
            for &i in &idx {
                let p = &mut sys.particles;
                p.x[i] -= s * ex;
                p.y[i] -= s * ey;
                if let Some(to) = arc_free(p, i, centre, [ex, ey], &sim_box) {
                    p.x[i] = to[0];
                    p.y[i] = to[1];
                }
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

/// The arc rule's landing for particle `i`, now at its fixed landing point `x`: the
/// point at the same distance `r = |x - C|` from the cruiser's centre `C`, at the
/// smallest rotation about `C` (either sense; counter-clockwise on a tie) where it
/// overlaps no other particle (touching counts as free; the angle is nudged 1e-12
/// past it), with its centre in the rear half (`(x - C) . e <= 0`) and at least its
/// radius from every wall. `x` itself when it overlaps nothing; `None` when no
/// such angle exists. Each other particle `j` at distance `rho` from `C` blocks the
/// open arc of angles within `acos((r^2 + rho^2 - d_ij^2) / (2 r rho))` of its
/// own; the nearest admissible angle is then `0`, an end of a blocked arc or a
/// point where the circle meets a wall's reach.
pub fn arc_free(
    p: &Particles,
    i: usize,
    centre: [f64; 2],
    e: [f64; 2],
    sim_box: &SimBox,
) -> Option<[f64; 2]> {
    use std::f64::consts::PI;
    let x = [p.x[i], p.y[i]];
    let a = 0.5 * p.d[i];
    let (ux, uy) = (x[0] - centre[0], x[1] - centre[1]);
    let r = ux.hypot(uy);
    let th0 = uy.atan2(ux);
    // An angle difference in (-pi, pi].
    let wrap = |t: f64| {
        let t = t.rem_euclid(2.0 * PI);
        if t > PI {
            t - 2.0 * PI
        } else {
            t
        }
    };
    // Blocked arcs (centre relative to th0, half-width).
    let mut blocked: Vec<(f64, f64)> = Vec::new();
    for j in 0..p.len() {
        if j == i {
            continue;
        }
        let dij = 0.5 * (p.d[i] + p.d[j]);
        let (vx, vy) = (p.x[j] - centre[0], p.y[j] - centre[1]);
        let rho = vx.hypot(vy);
        if (r - rho).abs() >= dij {
            continue; // never within reach at radius r
        }
        // Within reach, so c < 1; c <= -1 (r + rho <= d_ij, or either at C, where
        // the angle means nothing): the whole circle overlaps j.
        let c = (r * r + rho * rho - dij * dij) / (2.0 * r * rho);
        if rho == 0.0 || r == 0.0 || c <= -1.0 {
            return None;
        }
        blocked.push((wrap(vy.atan2(vx) - th0), c.min(1.0).acos()));
    }
    let free = |phi: f64| blocked.iter().all(|&(mid, h)| wrap(phi - mid).abs() >= h);
    if free(0.0) {
        return Some(x);
    }
    // Candidate angles: the ends of the blocked arcs, just outside, and where the
    // circle meets each wall's reach (distance `a`), just either side: the nearest
    // admissible angle is one of them (the rear half's ends never are: it is one arc
    // about angle 0, so leaving it ends the search on that side).
    let mut cands: Vec<f64> = Vec::with_capacity(2 * blocked.len() + 16);
    for &(mid, h) in &blocked {
        let h = h + 1e-12 * (1.0 + h);
        cands.push(wrap(mid + h));
        cands.push(wrap(mid - h));
    }
    for w in Wall::ALL {
        // distance(w, C + r u) = distance(w, C) + r (n . u) = a, with n . u = cos(th - th_n).
        let n = w.inward_normal();
        let k = (a - sim_box.distance(w, centre[0], centre[1])) / r;
        if k.abs() <= 1.0 {
            let (thn, h) = (n[1].atan2(n[0]), k.acos());
            for t in [thn + h, thn - h] {
                let t = wrap(t - th0);
                cands.extend([wrap(t + 1e-12), wrap(t - 1e-12)]);
            }
        }
    }
    cands.sort_by(|u, v| u.abs().total_cmp(&v.abs()).then(v.total_cmp(u)));
    for phi in cands {
        if !free(phi) {
            continue;
        }
        let th = th0 + phi;
        let to = [centre[0] + r * th.cos(), centre[1] + r * th.sin()];
        let rear = (to[0] - centre[0]) * e[0] + (to[1] - centre[1]) * e[1] <= 0.0;
        let clear = Wall::ALL
            .iter()
            .all(|&w| sim_box.distance(w, to[0], to[1]) >= a);
        if rear && clear {
            return Some(to);
        }
    }
    None
}

/// The furthest `t` a grain of radius `a` moved from `from` along the unit vector
/// `dir` may go and still land where the first-free rule means it to: its centre
/// inside the body (`|x - C| <= R`, so the body spring ejects it) and touching no
/// wall (at least `a` from each). Negative if `from` itself is outside that region.
pub fn landing_limit(
    centre: [f64; 2],
    radius: f64,
    sim_box: &SimBox,
    a: f64,
    from: [f64; 2],
    dir: [f64; 2],
) -> f64 {
    // Rim: |u + t dir| = R with u = from - C, the larger root.
    let u = [from[0] - centre[0], from[1] - centre[1]];
    let b = u[0] * dir[0] + u[1] * dir[1];
    let disc = b * b - (u[0] * u[0] + u[1] * u[1] - radius * radius);
    let mut t_max = if disc >= 0.0 { -b + disc.sqrt() } else { -1.0 };
    // Walls: the distance to each, h(t) = h(0) + t (n . dir), stays at least `a`.
    for w in Wall::ALL {
        let n = w.inward_normal();
        let approach = -(n[0] * dir[0] + n[1] * dir[1]);
        if approach > 0.0 {
            t_max = t_max.min((sim_box.distance(w, from[0], from[1]) - a) / approach);
        }
    }
    t_max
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
    use crate::model::contact_laws::cruiser_body;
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

    /// A body of radius `r` at (cx, 0) heading +x, a grain in its notch at
    /// cx + r - 0.96, and grains in a row along `-e` from its fixed landing (at
    /// cx - 1.46 for delta = 0.5 and r = 7.56) to cx - 4.6: the first free spot is at
    /// cx - 5.6.
    fn blocked_row(side: f64, cx: f64, r: f64) -> System {
        let c = Cruiser::new([cx, 0.0], r, [1.0, 0.0], Notch::default());
        let mut p = Particles::default();
        p.push(1, 1.0, 1.0, [cx + r - 0.96, 0.0], [0.0; 2]);
        for (k, x) in [-1.5, -2.5, -3.5, -4.6].into_iter().enumerate() {
            p.push(2 + k as u64, 1.0, 1.0, [cx + x, 0.0], [0.0; 2]);
        }
        System {
            sim_box: SimBox::new(side),
            particles: p,
            cruiser: Some(c),
            time: 0.0,
        }
    }

    #[test]
    fn first_free_landing_is_bounded_by_the_walls_and_the_body() {
        let first = |mut sys: System| {
            assert_eq!(pocketed(&sys), vec![0]);
            shift_pocketed_with(&mut sys, 0.5, ShiftLanding::FirstFree);
            sys
        };
        // A wide box: the free spot (inside the body, r = 5.6 < R) is taken.
        let wide = first(blocked_row(75.6, -1.0, 7.56));
        let x = wide.particles.x[0];
        assert!(
            (x - (-6.6)).abs() < 1e-9,
            "lands touching the last grain: {x}"
        );
        assert_eq!(landed_on_grains(&wide, &[0]), 0);
        // Left wall at x = -6.6: that spot is in it (a grain of radius 0.5 needs
        // x >= -6.1), so the grain keeps the fixed landing instead.
        let walled = first(blocked_row(13.2, -1.0, 7.56));
        let fixed: f64 = (-1.0 + 7.56 - 0.96) - (7.56 + 0.5);
        assert_eq!(walled.particles.x[0].to_bits(), fixed.to_bits());
        assert_eq!(landed_on_grains(&walled, &[0]), 1);
        // A smaller body: its rear rim (r = 5) comes before the free spot (5.6).
        let small = first(blocked_row(75.6, 0.0, 5.0));
        let fixed: f64 = (5.0 - 0.96) - (5.0 + 0.5);
        assert_eq!(small.particles.x[0].to_bits(), fixed.to_bits());
    }

    /// A body at `c` heading +x, one grain in its notch at `c + (6.6, w)`, and
    /// `blockers` (positions relative to the body's centre, d = 1).
    fn arc_scene(c: [f64; 2], w: f64, blockers: &[[f64; 2]]) -> System {
        let cr = Cruiser::new(c, 7.56, [1.0, 0.0], Notch::default());
        let mut p = Particles::default();
        p.push(1, 1.0, 1.0, [c[0] + 6.6, c[1] + w], [0.0; 2]);
        for (k, b) in blockers.iter().enumerate() {
            p.push(2 + k as u64, 1.0, 1.0, [c[0] + b[0], c[1] + b[1]], [0.0; 2]);
        }
        System {
            sim_box: SimBox::new(75.6),
            particles: p,
            cruiser: Some(cr),
            time: 0.0,
        }
    }

    /// The admissible rotation of smallest |phi| found by brute force (1e-5 rad
    /// steps), for particle 0 at its fixed landing in `sys`: the arc rule's oracle.
    fn nearest_free_by_scan(sys: &System) -> Option<f64> {
        let p = &sys.particles;
        let c = sys.cruiser.as_ref().unwrap();
        let (ux, uy) = (p.x[0] - c.pos[0], p.y[0] - c.pos[1]);
        let (r, th0) = (ux.hypot(uy), uy.atan2(ux));
        let ok = |phi: f64| {
            let x = c.pos[0] + r * (th0 + phi).cos();
            let y = c.pos[1] + r * (th0 + phi).sin();
            let grains = (1..p.len()).all(|j| (x - p.x[j]).hypot(y - p.y[j]) >= 1.0);
            let rear = (x - c.pos[0]) * c.heading[0] + (y - c.pos[1]) * c.heading[1] <= 0.0;
            let walls = Wall::ALL
                .iter()
                .all(|&w| sys.sim_box.distance(w, x, y) >= 0.5);
            grains && rear && walls
        };
        (0..=314_160)
            .flat_map(|k| [k as f64 * 1e-5, -(k as f64) * 1e-5])
            .find(|&phi| ok(phi))
    }

    /// Shift with both rules; returns (fixed, arc) and checks what every arc
    /// landing must satisfy against the brute-force oracle.
    fn arc_vs_fixed(sys: System) -> (System, System) {
        assert_eq!(pocketed(&sys), vec![0]);
        let (mut f, mut a) = (sys.clone(), sys);
        shift_pocketed_with(&mut f, 3.5, ShiftLanding::Fixed);
        shift_pocketed_with(&mut a, 3.5, ShiftLanding::Arc);
        let c = f.cruiser.as_ref().unwrap().pos;
        let polar = |s: &System| {
            let (ux, uy) = (s.particles.x[0] - c[0], s.particles.y[0] - c[1]);
            (ux.hypot(uy), uy.atan2(ux))
        };
        let ((r0, th0), (r, th)) = (polar(&f), polar(&a));
        match nearest_free_by_scan(&f) {
            Some(want) => {
                assert_eq!(landed_on_grains(&a, &[0]), 0);
                // The body spring depends on this distance only: same stored energy.
                assert!((r - r0).abs() < 1e-12, "distance {r} vs {r0}");
                let cr = f.cruiser.as_ref().unwrap();
                let body = |s: &System| {
                    let q = [s.particles.x[0] - c[0], s.particles.y[0] - c[1]];
                    assert!(!cr.in_channel([s.particles.x[0], s.particles.y[0]]));
                    cruiser_body(q, 1.0, cr.radius, cr.heading, 1.0).v
                };
                let (vf, va) = (body(&f), body(&a));
                assert!(
                    vf > 0.0 && (va - vf).abs() < 1e-12 * vf,
                    "body energy {va} vs {vf}"
                );
                let phi = (th - th0 + 3.0 * std::f64::consts::PI)
                    .rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                assert!(
                    (phi - want).abs() < 2e-5,
                    "nearest free angle {want}, got {phi}"
                );
            }
            None => {
                assert_eq!(a.particles.x[0].to_bits(), f.particles.x[0].to_bits());
                assert_eq!(a.particles.y[0].to_bits(), f.particles.y[0].to_bits());
            }
        }
        (f, a)
    }

    #[test]
    fn arc_landing_keeps_the_distance_and_takes_the_nearest_free_angle() {
        // Fixed landing at (6.6 - 11.06, 0.3) = (-4.46, 0.3): a grain on it, one
        // more on one side.
        let (f, a) = arc_vs_fixed(arc_scene([0.0, 0.0], 0.3, &[[-4.5, 0.2], [-4.2, -1.2]]));
        assert_eq!(landed_on_grains(&f, &[0]), 1);
        let q = &a.particles;
        assert!((q.y[0] - f.particles.y[0]).abs() > 0.2, "it did turn");
        // It stops touching a blocker.
        let closest = (1..q.len())
            .map(|j| (q.x[0] - q.x[j]).hypot(q.y[0] - q.y[j]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            closest >= 1.0 && closest - 1.0 < 1e-9,
            "touching: {closest}"
        );
        // With nothing on the landing point the two rules give the same bits.
        let (f, a) = arc_vs_fixed(arc_scene([0.0, 0.0], 0.3, &[[-1.0, 5.0]]));
        assert_eq!(f.particles.x[0].to_bits(), a.particles.x[0].to_bits());
    }

    #[test]
    fn arc_landing_respects_the_walls_the_rear_half_and_a_full_ring() {
        use std::f64::consts::PI;
        // The same blockers with the floor 1.0 below the body's centre (a grain of
        // radius 0.5 must stay above -0.5): the landing moves to the other side.
        let blockers = [[-4.5, 0.2], [-4.4, 1.3]];
        let (_, open) = arc_vs_fixed(arc_scene([0.0, 0.0], 0.3, &blockers));
        let floor = -37.8 + 1.0;
        let (_, walled) = arc_vs_fixed(arc_scene([0.0, floor], 0.3, &blockers));
        let (yo, yw) = (open.particles.y[0], walled.particles.y[0] - floor);
        assert!(yo < -0.5, "without the floor it turns below -0.5: {yo}");
        assert!(yw > 0.3, "with it, above the blockers: {yw}");
        // Blockers 0.88 apart all along the rear half of the landing's circle: the
        // only free angles are in the front half, so the fixed landing is kept.
        let r0 = (6.6f64 - 11.06).hypot(0.3);
        let ring: Vec<[f64; 2]> = (0..17)
            .map(|k| {
                let t = 0.5 * PI + PI * k as f64 / 16.0;
                [r0 * t.cos(), r0 * t.sin()]
            })
            .collect();
        let (f, a) = arc_vs_fixed(arc_scene([0.0, 0.0], 0.3, &ring));
        assert_eq!(nearest_free_by_scan(&f), None);
        assert_eq!(landed_on_grains(&a, &[0]), 1);
    }

    #[test]
    fn arc_landing_reenters_the_box_past_a_wall_that_the_circle_pokes_into() {
        // The landing circle (r = 4.55 about the body's centre) pokes 0.05 into the
        // left wall's reach around 180 degrees. A grain on the landing point (at
        // about 168.6 degrees) blocks up to 181 degrees, inside that reach, and one
        // more blocks the clockwise side to 132 degrees: the nearest admissible angle
        // is where the circle leaves the wall's reach again (about 188.5 degrees), not
        // an end of a blocked arc.
        let fixed: [f64; 2] = [6.6 - (7.56 + 3.5), 0.9];
        let r0 = fixed[0].hypot(fixed[1]);
        let cx = -37.8 + 0.5 - 0.05 + r0;
        let t = 145f64.to_radians();
        let blockers = [fixed, [r0 * t.cos(), r0 * t.sin()]];
        let (_, a) = arc_vs_fixed(arc_scene([cx, 0.0], 0.9, &blockers));
        let (x, y) = (a.particles.x[0], a.particles.y[0]);
        assert!(y < 0.0, "counter-clockwise, past 180 degrees: {y}");
        assert!((x - (-37.8 + 0.5)).abs() < 1e-9, "on the wall's reach: {x}");
    }

    #[test]
    fn landing_limit_is_the_nearer_of_rim_and_wall() {
        let b = SimBox::new(20.0); // walls at +-10
                                   // From the centre along -x: rim at t = 7.56, wall contact at t = 9.5.
        let t = landing_limit([0.0, 0.0], 7.56, &b, 0.5, [0.0, 0.0], [-1.0, 0.0]);
        assert!((t - 7.56).abs() < 1e-12);
        // Body centred at x = -5: rim at t = 12.56, wall at t = 9.5.
        let t = landing_limit([-5.0, 0.0], 7.56, &b, 0.5, [0.0, 0.0], [-1.0, 0.0]);
        assert!((t - 9.5).abs() < 1e-12);
        // Downward, floor at y = -10.
        let t = landing_limit([0.0, -6.0], 7.56, &b, 0.7, [0.0, -6.0], [0.0, -1.0]);
        assert!((t - 3.3).abs() < 1e-12);
    }
}
