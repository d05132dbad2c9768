//! The one thing a backend supplies: a [`Detector`] keeps a
//! [`Candidates`] list that is a superset of every contact at the current
//! positions; [`crate::engine::forces`] evaluates the laws on it.

use crate::engine::candidates::Candidates;
use crate::engine::team::Team;
use crate::model::system::System;

/// The pair kernel's skin where a detector's list is loose
/// ([`Detector::kept_pair_skin`]). From `cruiser bench --pair-skin` runs on the
/// bench packing: 0.05 and 0.1 within the host's noise of each other. A smaller
/// skin computes fewer pairs near rest, a larger one refilters less often after
/// an ejection.
pub const KEPT_PAIR_SKIN: f64 = 0.05;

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
    /// The reference positions `(x, y)` of the detector's displacement check, if
    /// it has a valid one for `n` particles. The integrator then computes the
    /// [`Moved`] summary in its drift pass and calls [`Detector::update_moved_on`],
    /// which saves the detector a pass over the particles.
    fn reference(&self, n: usize) -> Option<(&[f64], &[f64])> {
        let _ = n;
        None
    }
    /// [`Detector::update`], given the squared displacements from
    /// [`Detector::reference`] (computed at the current positions), with a
    /// `team` of two threads it may use. Must decide exactly as `update` would,
    /// and give the same candidates, in the same order, with or without a team.
    fn update_moved_on(
        &mut self,
        sys: &System,
        cand: &mut Candidates,
        moved: Moved,
        team: Option<&Team>,
    ) -> bool {
        let _ = (moved, team);
        self.update(sys, cand)
    }
    /// Whether [`Detector::update_moved_on`] with this summary would do anything but
    /// return `false`: rebuild, or look at the particles (a check). `false` lets
    /// the integrator skip the call (a two-thread segment, whose storage order is
    /// not the detector's, [`crate::engine::split_order`]); `true`, the default,
    /// is always safe.
    fn needs_update(&self, sys: &System, moved: Moved) -> bool {
        let _ = (sys, moved);
        true
    }
    /// The cruiser position of the detector's [`Detector::reference`], if it keeps
    /// one: with the particles' reference, where the current candidates were
    /// built (a checkpoint stores both to rebuild the same candidates,
    /// `protocol::checkpoint`).
    fn cruiser_reference(&self) -> Option<[f64; 2]> {
        None
    }
    /// The pair kernel's default skin with this detector's candidates
    /// ([`Simulation::pair_skin`](crate::engine::simulation::Simulation::pair_skin)):
    /// `Some` where the list holds enough pairs that cannot touch for the kept
    /// pairs to pay (`cruiser bench`'s `speedup_kept_pairs_median_round`),
    /// `None` (the default: the whole list) where it is tight.
    fn kept_pair_skin(&self) -> Option<f64> {
        None
    }
    /// Whether the pair list's order follows the particles' places in space
    /// (native's, in cell order), so that a two-thread segment's parts keep it;
    /// `false` (the default: rapier's list is sorted by index, random in
    /// space) puts them in a sweep through the sorted storage
    /// ([`crate::engine::split_order`]; the same bits either way).
    fn list_in_space(&self) -> bool {
        false
    }
}

/// The two largest squared displacements `dx^2 + dy^2` of the particles from the
/// detector's [`Detector::reference`] (`m1 >= m2 >= 0`; NaN displacements are
/// ignored, as by the detectors' own checks).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Moved {
    /// Largest squared displacement.
    pub m1: f64,
    /// Second largest squared displacement.
    pub m2: f64,
}

impl Moved {
    /// Account for one more squared displacement `d2` (NaN is ignored).
    #[inline]
    pub fn insert(&mut self, d2: f64) {
        if d2 > self.m2 {
            if d2 > self.m1 {
                self.m2 = self.m1;
                self.m1 = d2;
            } else {
                self.m2 = d2;
            }
        }
    }

    /// The summary of `x, y` against the reference `rx, ry`, by the detectors'
    /// scalar arithmetic (the reference for the fused drift pass).
    pub fn of(x: &[f64], y: &[f64], rx: &[f64], ry: &[f64]) -> Self {
        let mut out = Self::default();
        let n = x.len().min(y.len()).min(rx.len()).min(ry.len());
        for i in 0..n {
            let dx = x[i] - rx[i];
            let dy = y[i] - ry[i];
            out.insert(dx * dx + dy * dy);
        }
        out
    }
}
