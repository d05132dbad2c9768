//! Reproducibility: a seeded random state evolves bit-identically, and observing a
//! run (energies every 100 steps) does not change its trajectory.

mod common;

use common::{model, paper_cruiser, simulation, state_bits, system, Disc};
use cruiser::engine::simulation::Simulation;
use cruiser::model::system::System;
use cruiser::model::units::{D_LARGE, D_SMALL};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random scene from `seed`: 400 discs uniform in a 40 x 40 box (overlaps
/// allowed) outside a free cruiser of radius 7.56 heading +y, random velocities.
fn random_state(seed: u64) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = 40.0;
    let c = paper_cruiser([0.0, -6.0], [0.0, 1.0]);
    let mut discs = Vec::new();
    while discs.len() < 400 {
        let x = rng.random_range(-19.0..19.0);
        let y = rng.random_range(-19.0..19.0);
        if (x - c.pos[0]).hypot(y - c.pos[1]) < c.radius {
            continue;
        }
        let d = if rng.random_bool(0.5) {
            D_SMALL
        } else {
            D_LARGE
        };
        let v = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
        discs.push(Disc::new(d, [x, y], v));
    }
    system(side, &discs, Some(c))
}

fn sim(seed: u64) -> Simulation {
    let mut s = simulation(random_state(seed), model(0.5, 1e-3, 0.01));
    // Random placement overlaps deeply at first (that is what the protocol's
    // overlap removal is for); this test is about bits, not about the health check.
    s.max_overlap = 2.0;
    s
}

const STEPS: u64 = 5_000;

#[test]
fn same_seed_gives_bit_identical_final_state() {
    assert_eq!(state_bits(&random_state(3)), state_bits(&random_state(3)));
    assert_ne!(state_bits(&random_state(3)), state_bits(&random_state(4)));
    let mut a = sim(3);
    let mut b = sim(3);
    a.run(STEPS).unwrap();
    b.run(STEPS).unwrap();
    let (sa, sb) = (state_bits(&a.sys), state_bits(&b.sys));
    assert_eq!(sa.len(), 4 * 400 + 4);
    let differ = sa.iter().zip(&sb).filter(|(x, y)| x != y).count();
    assert_eq!(differ, 0, "{differ} of {} values differ", sa.len());
    // The run did something: the state moved away from the start.
    assert_ne!(sa, state_bits(&random_state(3)));
    let c = a.sys.cruiser.as_ref().unwrap();
    assert!(c.vel != [0.0, 0.0], "cruiser never moved");
}

#[test]
fn observing_energies_does_not_change_the_trajectory() {
    let mut observed = sim(5);
    let mut plain = sim(5);
    let mut energies = Vec::new();
    for _ in 0..STEPS / 100 {
        for _ in 0..100 {
            observed.step();
        }
        energies.push(observed.energies().total());
    }
    for _ in 0..STEPS {
        plain.step();
    }
    assert!(energies.iter().all(|e| e.is_finite()));
    assert_eq!(state_bits(&observed.sys), state_bits(&plain.sys));
    // Observing again at the end, twice, gives the same numbers and no change.
    let before = state_bits(&plain.sys);
    let (e1, e2) = (plain.energies(), plain.energies());
    assert_eq!(e1, e2);
    assert_eq!(before, state_bits(&plain.sys));
}
