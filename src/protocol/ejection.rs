//! Protocol step 5: the ejection. Every particle whose centre lies in the pocket
//! is moved by `-(R + delta) e`, into the rear half of the cruiser's body, from
//! where the body spring ejects it.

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
    let idx = pocketed(sys);
    let Some(c) = &sys.cruiser else {
        return Vec::new();
    };
    let s = c.radius + delta;
    let (ex, ey) = (c.heading[0], c.heading[1]);
    let p = &mut sys.particles;
    for &i in &idx {
        p.x[i] -= s * ex;
        p.y[i] -= s * ey;
    }
    idx.iter().map(|&i| p.id[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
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
}
