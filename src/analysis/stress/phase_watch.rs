//! The phase boundaries of one ejection, found online while it is simulated, so
//! that the state can be kept at each one: before the shift, just after it, the
//! end of phase I, the end of phase II, relaxed.
//!
//! The rules are those of [`crate::analysis::phases::detect`], applied sample by
//! sample: phase I ends at the first sample whose force along the heading is
//! `<= 0` (force rule) or that no ejected particle touches the cruiser
//! (contact rule); phase II at the first sample from there on whose velocity
//! along the heading is `<= 0` (possibly the same sample). A boundary that never
//! comes is the relaxed state, as `detect` puts it at the end of the series.

use crate::analysis::phases::{PhaseRule, Sample};

/// A phase boundary of an ejection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Boundary {
    /// The relaxed state the ejection starts from.
    BeforeShift,
    /// Right after the pocketed particles were shifted.
    AfterShift,
    /// End of phase I.
    EndPhaseI,
    /// End of phase II.
    EndPhaseII,
    /// End of the relaxation.
    Relaxed,
}

impl Boundary {
    /// All five, in time order.
    pub const ALL: [Boundary; 5] = [
        Boundary::BeforeShift,
        Boundary::AfterShift,
        Boundary::EndPhaseI,
        Boundary::EndPhaseII,
        Boundary::Relaxed,
    ];

    /// File-name form.
    pub fn name(self) -> &'static str {
        match self {
            Boundary::BeforeShift => "before_shift",
            Boundary::AfterShift => "after_shift",
            Boundary::EndPhaseI => "end_phase_i",
            Boundary::EndPhaseII => "end_phase_ii",
            Boundary::Relaxed => "relaxed",
        }
    }

    /// Caption form.
    pub fn label(self) -> &'static str {
        match self {
            Boundary::BeforeShift => "before the shift",
            Boundary::AfterShift => "just after the shift",
            Boundary::EndPhaseI => "end of phase I",
            Boundary::EndPhaseII => "end of phase II",
            Boundary::Relaxed => "relaxed",
        }
    }

    /// From [`Boundary::name`].
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|b| b.name() == s)
    }
}

/// Which boundaries a sample crossed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Crossed {
    /// Phase I ended at this sample.
    pub end_i: bool,
    /// Phase II ended at this sample.
    pub end_ii: bool,
}

/// The online detector.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseWatch {
    rule: PhaseRule,
    end_i: bool,
    end_ii: bool,
}

impl PhaseWatch {
    /// A detector with the scene's phase rule.
    pub fn new(rule: PhaseRule) -> Self {
        Self {
            rule,
            end_i: false,
            end_ii: false,
        }
    }

    /// Feed the next sample.
    pub fn push(&mut self, s: &Sample) -> Crossed {
        let mut c = Crossed::default();
        if !self.end_i {
            let hit = match self.rule {
                PhaseRule::Force => s.force <= 0.0,
                PhaseRule::Contact => s.ejected_touching == 0,
            };
            if hit {
                self.end_i = true;
                c.end_i = true;
            }
        }
        if self.end_i && !self.end_ii && s.velocity <= 0.0 {
            self.end_ii = true;
            c.end_ii = true;
        }
        c
    }

    /// Whether both boundaries have been seen.
    pub fn done(&self) -> bool {
        self.end_i && self.end_ii
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::phases::detect;
    use rand::{Rng, SeedableRng};

    #[test]
    fn online_boundaries_are_those_of_detect() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
        let mut reached = [0usize; 2];
        for trial in 0..2000 {
            let n = rng.random_range(1..40);
            let s: Vec<Sample> = (0..n)
                .map(|k| Sample {
                    t: k as f64,
                    velocity: rng.random_range(-0.3..1.0),
                    displacement: 0.0,
                    ejected_touching: rng.random_range(0..3),
                    force: if rng.random_bool(0.1) {
                        0.0
                    } else {
                        rng.random_range(-0.5..1.0)
                    },
                })
                .collect();
            for rule in [PhaseRule::Force, PhaseRule::Contact] {
                let p = detect(&s, rule).unwrap();
                let mut w = PhaseWatch::new(rule);
                let (mut e1, mut e2) = (None, None);
                for x in &s {
                    let c = w.push(x);
                    if c.end_i {
                        e1 = Some(x.t);
                    }
                    if c.end_ii {
                        e2 = Some(x.t);
                    }
                }
                // Never reached: detect puts it at the last sample.
                let last = s.last().unwrap().t;
                assert_eq!(e1.unwrap_or(last), p.end_i, "trial {trial} {rule:?}");
                assert_eq!(e2.unwrap_or(last), p.end_ii, "trial {trial} {rule:?}");
                reached[0] += usize::from(e1.is_some());
                reached[1] += usize::from(e2.is_some());
            }
        }
        // Both branches (reached and not) were exercised.
        assert!(reached[0] > 100 && reached[0] < 3900, "{reached:?}");
        assert!(reached[1] > 100 && reached[1] < 3900, "{reached:?}");
    }

    #[test]
    fn names_round_trip() {
        for b in Boundary::ALL {
            assert_eq!(Boundary::parse(b.name()), Some(b));
        }
        assert_eq!(Boundary::parse("phase_iii"), None);
    }
}
