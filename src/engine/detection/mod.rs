//! Contact detection: the backends that fill the force loop's candidate list.
//!
//! - [`detector`]: the [`Detector`](detector::Detector) trait every backend
//!   implements, and the drift pass's displacement summary
//! - [`native`]: cell list + Verlet list, the reference and the fast one
//! - [`rapier`]: rapier2d's collision pipeline, with the paper's laws replacing
//!   its contacts
//! - [`brute_force`]: all pairs, the test oracle
//!
//! [`for_spec`] builds the backend a scene asks for ([`Backend`], [`DetectionSpec`]).

pub mod brute_force;
pub mod detector;
pub mod native;
pub mod rapier;

use crate::model::system::System;
use detector::Detector;
use serde::{Deserialize, Serialize};

/// Which contact-detection backend runs the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// rapier2d detects contacts; the paper's laws replace rapier's contacts.
    #[default]
    Rapier,
    /// The native cell-list / Verlet-list backend (the reference).
    Native,
}

/// How often the rapier backend re-runs its detection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DetectionMode {
    /// Detect with a prediction distance (skin) and reuse candidates (default).
    #[default]
    Amortised,
    /// Detect every step.
    EveryStep,
}

/// Contact-detection settings (the scenario's `[detection]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct DetectionSpec {
    /// Verlet skin / rapier prediction distance (length). Omitted: each backend's
    /// tuned value (native 0.3, rapier 0.6, measured by `bench`); the skin never
    /// changes a result, only the cost.
    pub skin: Option<f64>,
    /// Rapier only: amortised (default) or every step.
    pub mode: DetectionMode,
    /// The pair kernel computes only the candidate pairs within this distance
    /// of touching, filtered again when the particles have moved it (length;
    /// `0`: every candidate pair). Omitted: the backend's default (rapier
    /// amortised 0.05, native none: its list is tight enough;
    /// `Detector::kept_pair_skin`). Like the skin, it never changes a result
    /// (the same bits), only the cost.
    pub pair_skin: Option<f64>,
}

impl DetectionSpec {
    /// The settings of the preparation (overlap removal, settling) for `backend`:
    /// these, with rapier's skin, when omitted, its
    /// [`rapier::RapierDetector::SETTLING_SKIN`] instead of the relaxations' tuned
    /// one. Trajectories are the same bits at any rapier skin; only the energy
    /// budget's lane sums see the skin, and the preparation keeps no budget.
    pub fn for_preparation(&self, backend: Backend) -> DetectionSpec {
        let mut d = self.clone();
        if backend == Backend::Rapier && d.mode == DetectionMode::Amortised && d.skin.is_none() {
            d.skin = Some(rapier::RapierDetector::SETTLING_SKIN);
        }
        d
    }
}

/// The detector a scene asks for.
pub fn for_spec(
    backend: Backend,
    spec: &DetectionSpec,
    sys: &System,
) -> Result<Box<dyn Detector>, String> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preparation_skin_only_where_rapier_amortised_has_none() {
        let settle = Some(rapier::RapierDetector::SETTLING_SKIN);
        let d = DetectionSpec::default();
        assert_eq!(d.for_preparation(Backend::Rapier).skin, settle);
        assert_eq!(d.for_preparation(Backend::Native), d);
        let set = DetectionSpec {
            skin: Some(0.45),
            ..d.clone()
        };
        assert_eq!(set.for_preparation(Backend::Rapier), set);
        let every = DetectionSpec {
            mode: DetectionMode::EveryStep,
            ..d
        };
        assert_eq!(every.for_preparation(Backend::Rapier), every);
    }
}
