//! ROUGH timing of one step with each detector on a ~4000-disc packing (the paper's
//! 2048 + 2048 discs at phi = 0.833, cruiser at the horizontal start, centres within R
//! removed). Wall-clock on a shared machine, a few hundred steps each: indicative only.
//!
//! `cargo test --release --test rapier_timing -- --ignored --nocapture`

use std::time::Instant;

use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::detector::Detector;
use cruiser::engine::detection::native::VerletList;
use cruiser::engine::detection::rapier::{RapierDetector, RapierMode};
use cruiser::engine::simulation::Simulation;
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::params::ModelParams;
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::walls::SimBox;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn paper_packing() -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let side = SimBox::side_for_packing_fraction(2048.0 * (1.0 + 1.96), 0.833);
    let half = 0.5 * side;
    let mut p = Particles::default();
    for k in 0..4096u64 {
        let d = if k % 2 == 0 { 1.0 } else { 1.4 };
        let pos = [rng.random_range(-half..half), rng.random_range(-half..half)];
        p.push(k, d, d * d, pos, [0.0; 2]);
    }
    let c = Cruiser::new([-0.2 * side, 0.0], 0.1 * side, [1.0, 0.0], Notch::default());
    let (x, y) = (p.x.clone(), p.y.clone());
    p.retain(|i| (x[i] - c.pos[0]).hypot(y[i] - c.pos[1]) > c.radius);
    System {
        sim_box: SimBox::new(side),
        particles: p,
        cruiser: Some(c),
        time: 0.0,
    }
}

#[test]
#[ignore]
fn rough_step_cost_4000_discs() {
    let model = ModelParams::default();
    // Let the random overlaps blow apart first, so the timed phase is a settling
    // packing rather than the initial explosion.
    let mut warm = Simulation::new(
        paper_packing(),
        model.clone(),
        Box::new(VerletList::new(0.3)),
    );
    warm.max_overlap = 2.0;
    warm.run(2000).unwrap();
    let sys = warm.sys.clone();
    println!("{} discs, L = {:.2}", sys.particles.len(), sys.sim_box.side);
    let steps = 300;
    let dets: Vec<Box<dyn Detector>> = vec![
        Box::new(VerletList::new(0.3)),
        Box::new(RapierDetector::new(
            &sys,
            RapierMode::Amortised { skin: 0.3 },
        )),
        Box::new(RapierDetector::new(&sys, RapierMode::EveryStep)),
    ];
    // Cost of one full detection (invalidate + update at the same positions).
    let full: Vec<Box<dyn Detector>> = vec![
        Box::new(VerletList::new(0.3)),
        Box::new(RapierDetector::new(
            &sys,
            RapierMode::Amortised { skin: 0.3 },
        )),
        Box::new(RapierDetector::new(&sys, RapierMode::EveryStep)),
    ];
    for mut det in full {
        let mut cand = Candidates::default();
        det.update(&sys, &mut cand);
        let reps = 20;
        let t = Instant::now();
        for _ in 0..reps {
            det.invalidate();
            det.update(&sys, &mut cand);
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
        println!(
            "ROUGH {:>18}: {ms:.3} ms per full detection ({} pair candidates)",
            det.name(),
            cand.pairs.len()
        );
    }
    for det in dets {
        let mut sim = Simulation::new(sys.clone(), model.clone(), det);
        sim.max_overlap = 2.0;
        sim.run(20).unwrap();
        let d0 = sim.detections();
        let t = Instant::now();
        sim.run(steps).unwrap();
        let ms = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
        println!(
            "ROUGH {:>18}: {ms:.3} ms/step ({} detections in {steps} steps)",
            sim.backend_name(),
            sim.detections() - d0
        );
    }
}
