//! A jittered square-lattice packing: the benchmarks' and the engine tests'
//! system of any size (the paper's packing comes from [`crate::protocol`]).

use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::walls::SimBox;

/// A packing of `n` discs (half small, half large, alternating) at phi = 0.833 in
/// a square box, no cruiser, placed on a jittered square lattice (spacing
/// `L / ceil(sqrt(n))`, ~1.09 d_s at phi = 0.833: the large discs overlap their
/// neighbours by up to ~0.3 d_s at first, so the timed phase is a packing that
/// expands and settles, with a contact count close to the relaxed one).
pub fn jittered_lattice(n: usize, seed: u64) -> System {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (ds, dl) = (crate::model::units::D_SMALL, crate::model::units::D_LARGE);
    let ns = n / 2;
    let sum_d2 = ns as f64 * ds * ds + (n - ns) as f64 * dl * dl;
    let side = SimBox::side_for_packing_fraction(sum_d2, 0.833);
    let k = (n as f64).sqrt().ceil() as usize;
    let a = side / k as f64;
    let half = 0.5 * side;
    let mut p = Particles::default();
    let mut id = 0u64;
    'outer: for row in 0..k {
        for col in 0..k {
            if id as usize == n {
                break 'outer;
            }
            let d = if (row + col) % 2 == 0 { ds } else { dl };
            let jx = rng.random_range(-0.05..0.05) * a;
            let jy = rng.random_range(-0.05..0.05) * a;
            let x = -half + (col as f64 + 0.5) * a + jx;
            let y = -half + (row as f64 + 0.5) * a + jy;
            p.push(
                id + 1,
                d,
                crate::model::units::disc_mass(d),
                [x, y],
                [0.0; 2],
            );
            id += 1;
        }
    }
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: None,
        time: 0.0,
    }
}
