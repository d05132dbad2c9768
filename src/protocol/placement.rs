//! Protocol steps 1-2: random placement and cruiser insertion.

use crate::io::scenario::PackingSpec;
use crate::model::cruiser::Cruiser;
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::units::disc_mass;
use crate::model::walls::SimBox;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Step 1: `N_s` small and `N_l` large centres uniform in the box, overlaps allowed.
/// Ids run `1..=N_s + N_l` (small first); mass `m = d^2`.
pub fn random_packing(spec: &PackingSpec, rng: &mut ChaCha8Rng) -> System {
    let side = spec.box_side();
    let half = 0.5 * side;
    let mut p = Particles::default();
    let n = spec.n_small + spec.n_large;
    for k in 0..n {
        let d = if k < spec.n_small {
            spec.d_small
        } else {
            spec.d_large
        };
        // Keep centres at least a radius from the walls so no disc starts past one.
        let lim = half - 0.5 * d;
        let x = rng.random_range(-lim..lim);
        let y = rng.random_range(-lim..lim);
        p.push(k as u64 + 1, d, disc_mass(d), [x, y], [0.0, 0.0]);
    }
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: None,
        time: 0.0,
    }
}

/// Step 2: insert the cruiser and remove every particle whose centre lies within
/// `R` of its centre. Returns the number removed.
pub fn insert_cruiser(sys: &mut System, cruiser: Cruiser) -> usize {
    let (c, r2) = (cruiser.pos, cruiser.radius * cruiser.radius);
    let p = &sys.particles;
    let keep: Vec<bool> = (0..p.len())
        .map(|i| (p.x[i] - c[0]).powi(2) + (p.y[i] - c[1]).powi(2) >= r2)
        .collect();
    let before = p.len();
    sys.particles.retain(|i| keep[i]);
    sys.cruiser = Some(cruiser);
    before - sys.particles.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::scenario::CruiserSpec;
    use rand::SeedableRng;

    #[test]
    fn removed_count_near_expected() {
        // Expected: N * pi R^2 / L^2 = 4096 * pi * 0.01 ~= 128.7.
        let spec = PackingSpec::default();
        let mut total = 0;
        for seed in 0..8 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut sys = random_packing(&spec, &mut rng);
            assert_eq!(sys.particles.len(), 4096);
            let c = CruiserSpec::default().build(sys.sim_box.side);
            let removed = insert_cruiser(&mut sys, c.clone());
            assert!((90..=170).contains(&removed), "{removed}");
            total += removed;
            for i in 0..sys.particles.len() {
                let r = ((sys.particles.x[i] - c.pos[0]).powi(2)
                    + (sys.particles.y[i] - c.pos[1]).powi(2))
                .sqrt();
                assert!(r >= c.radius);
            }
        }
        let mean = total as f64 / 8.0;
        assert!((mean - 128.7).abs() < 12.0, "{mean}");
    }
}
