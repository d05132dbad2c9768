//! The three phases of one ejection (the paper's Fig. 2), detected from its time
//! series:
//! - phase I ends, by [`PhaseRule::Contact`] (the rule we were given), when none of
//!   the ejected particles touches the cruiser any more; by [`PhaseRule::Force`]
//!   (the default), when the total force along the heading first drops to zero or
//!   below, i.e. at the velocity peak. The paper describes phase I as "the force
//!   falls from a high value to ~0 while the cruiser reaches its peak velocity". In
//!   our runs the ejected particles usually stay pressed against the cruiser's rear
//!   by the packing for the whole relaxation, so the contact rule often never ends
//!   phase I; the force rule follows the paper's description. Both ends are
//!   recorded.
//! - phase II ends when the velocity along the heading first drops to zero or below
//!   after phase I;
//! - phase III runs to the end of the relaxation.
//!
//! Boundaries are resolved to the series stride; a boundary that never occurs is
//! put at the end of the series (the phase lasted the whole relaxation).

/// One sample of an ejection's time series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time since the shift.
    pub t: f64,
    /// Cruiser velocity along the heading.
    pub velocity: f64,
    /// Cruiser displacement along the heading (any fixed origin).
    pub displacement: f64,
    /// Ejected particles still touching the cruiser.
    pub ejected_touching: usize,
    /// Total force on the cruiser along the heading.
    pub force: f64,
}

/// How the end of phase I is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseRule {
    /// The force along the heading first drops to zero or below (default).
    #[default]
    Force,
    /// No ejected particle touches the cruiser any more.
    Contact,
}

/// Phase boundaries and what each phase contributed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phases {
    /// End of phase I by the chosen rule (time since the shift).
    pub end_i: f64,
    /// End of phase I by the contact rule (whatever rule was chosen).
    pub end_i_contact: f64,
    /// End of phase II.
    pub end_ii: f64,
    /// Peak velocity along the heading, and when.
    pub peak_velocity: f64,
    /// Time of the peak velocity.
    pub peak_time: f64,
    /// Displacement gained in phases I, II and III.
    pub gained: [f64; 3],
}

/// Detect the phases of one ejection; `None` for an empty series.
pub fn detect(s: &[Sample], rule: PhaseRule) -> Option<Phases> {
    let first = s.first()?;
    let last = s.last()?;
    let contact = s
        .iter()
        .position(|x| x.ejected_touching == 0)
        .unwrap_or(s.len() - 1);
    let i1 = match rule {
        PhaseRule::Contact => contact,
        PhaseRule::Force => s.iter().position(|x| x.force <= 0.0).unwrap_or(s.len() - 1),
    };
    let i2 = s[i1..]
        .iter()
        .position(|x| x.velocity <= 0.0)
        .map(|k| k + i1)
        .unwrap_or(s.len() - 1);
    let (ip, peak) = s
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |(bi, bv), (i, x)| {
            if x.velocity > bv {
                (i, x.velocity)
            } else {
                (bi, bv)
            }
        });
    Some(Phases {
        end_i: s[i1].t,
        end_i_contact: s[contact].t,
        end_ii: s[i2].t,
        peak_velocity: peak,
        peak_time: s[ip].t,
        gained: [
            s[i1].displacement - first.displacement,
            s[i2].displacement - s[i1].displacement,
            last.displacement - s[i2].displacement,
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit-time samples with displacement the running sum of velocity and the
    /// force its forward difference.
    fn series(v: &[f64], touching: &[usize]) -> Vec<Sample> {
        let mut x = 0.0;
        (0..v.len())
            .map(|k| {
                x += v[k];
                Sample {
                    t: k as f64,
                    velocity: v[k],
                    displacement: x,
                    ejected_touching: touching[k],
                    force: v.get(k + 1).map_or(0.0, |n| n - v[k]),
                }
            })
            .collect()
    }

    #[test]
    fn three_phases_found_where_defined() {
        // Push while two particles touch (t < 3), coast to a stop at t = 6, then jitter.
        let v = [0.1, 0.3, 0.5, 0.4, 0.2, 0.1, -0.05, 0.02, -0.01, 0.0];
        let t = [2, 2, 1, 0, 0, 0, 0, 0, 0, 0];
        let p = detect(&series(&v, &t), PhaseRule::Contact).unwrap();
        assert_eq!(p.end_i, 3.0);
        assert_eq!(p.end_i_contact, 3.0);
        assert_eq!(p.end_ii, 6.0);
        assert_eq!(p.peak_velocity, 0.5);
        assert_eq!(p.peak_time, 2.0);
        let total: f64 = v.iter().sum();
        let sum: f64 = p.gained.iter().sum();
        assert!((total - 0.1 - sum).abs() < 1e-12, "{total} {sum}");
        assert!((p.gained[0] - (0.3 + 0.5 + 0.4)).abs() < 1e-12);
    }

    #[test]
    fn force_rule_ends_phase_one_at_the_velocity_peak() {
        let v = [0.1, 0.3, 0.5, 0.4, 0.2, 0.1, -0.05, 0.02, -0.01, 0.0];
        let p = detect(&series(&v, &[1; 10]), PhaseRule::Force).unwrap();
        // Force (forward difference) first <= 0 at t = 2, where v peaks.
        assert_eq!(p.end_i, 2.0);
        assert_eq!(p.peak_time, 2.0);
        assert_eq!(p.end_ii, 6.0);
        // Never released by contact: the contact end is the series end.
        assert_eq!(p.end_i_contact, 9.0);
    }

    #[test]
    fn never_released_means_phase_one_lasts_throughout() {
        let p = detect(&series(&[0.1, 0.2, 0.1], &[1, 1, 1]), PhaseRule::Contact).unwrap();
        assert_eq!(p.end_i, 2.0);
        assert_eq!(p.end_ii, 2.0);
        assert_eq!(p.gained[1], 0.0);
        assert!(detect(&[], PhaseRule::Force).is_none());
    }
}
