//! The all-pairs detector: O(N^2), the test oracle of the other backends.

use super::detector::Detector;
use crate::engine::candidates::Candidates;
use crate::model::system::System;
use crate::model::walls::Wall;

/// Every pair, every wall, every particle against the cruiser: O(N^2), for tests.
#[derive(Debug, Default)]
pub struct BruteForce {
    built_for: Option<usize>,
    detections: u64,
}

impl Detector for BruteForce {
    fn update(&mut self, sys: &System, cand: &mut Candidates) -> bool {
        let n = sys.particles.len();
        if self.built_for == Some(n) {
            return false;
        }
        cand.clear();
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                cand.pairs.push([i, j]);
            }
            for w in Wall::ALL {
                cand.walls.push((i, w));
            }
            if sys.cruiser.is_some() {
                cand.cruiser.push(i);
            }
        }
        self.built_for = Some(n);
        self.detections += 1;
        true
    }
    fn invalidate(&mut self) {
        self.built_for = None;
    }
    fn name(&self) -> String {
        "brute-force".into()
    }
    fn detections(&self) -> u64 {
        self.detections
    }
}
