//! Contact detection: the only thing a backend supplies.
//!
//! A [`Detector`] keeps a [`Candidates`] list that is a superset of every contact
//! at the current positions; [`crate::forces`] evaluates the laws on it. Backends:
//! [`native::VerletList`] (cell list + Verlet list, the reference and the fast one),
//! [`BruteForce`] (all pairs, the test oracle) and [`rapier::RapierDetector`]
//! (rapier2d's collision pipeline, with the paper's laws replacing its contacts).

pub mod native;
pub mod rapier;

use crate::forces::Candidates;
use crate::system::System;
use crate::walls::Wall;

/// A contact-detection backend.
pub trait Detector: Send {
    /// Make `cand` cover every contact at the current positions of `sys`.
    /// Returns true if the candidates were rebuilt.
    fn update(&mut self, sys: &System, cand: &mut Candidates) -> bool;
    /// Positions were changed by hand (or the particle set changed): the next
    /// [`Detector::update`] must detect from scratch.
    fn invalidate(&mut self);
    /// Short name for reports (`native`, `rapier-amortised`, ...).
    fn name(&self) -> String;
    /// Number of full detections so far.
    fn detections(&self) -> u64;
}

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

/// The detector a scenario asks for.
pub fn for_scenario(
    backend: crate::scenario::Backend,
    spec: &crate::scenario::DetectionSpec,
    sys: &System,
) -> Result<Box<dyn Detector>, String> {
    use crate::scenario::{Backend, DetectionMode};
    Ok(match backend {
        Backend::Native => Box::new(native::VerletList::new(
            spec.skin.unwrap_or(native::VerletList::DEFAULT_SKIN),
        )),
        Backend::Rapier => {
            let mode = match spec.mode {
                DetectionMode::Amortised => rapier::RapierMode::Amortised {
                    skin: spec.skin.unwrap_or(rapier::RapierDetector::TUNED_SKIN),
                },
                DetectionMode::EveryStep => rapier::RapierMode::EveryStep,
            };
            Box::new(rapier::RapierDetector::new(sys, mode))
        }
    })
}
