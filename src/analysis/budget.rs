//! The energy budget of one ejection: where the energy the shift stores goes.
//!
//! The shift moves the pocketed grains into the cruiser's body (protocol step 5),
//! which changes the potential energy by `E_shift` (by term: mostly the body
//! springs, plus the pair springs of a grain that lands on another, and gravity
//! in the vertical scenes). The relaxation that follows turns it into motion and
//! dissipates it. Over the relaxation, with `K` the kinetic and `V` the potential
//! energy (springs and gravity), energy conservation reads
//!
//! `(K + V)(start) - (K + V)(end) = D_pair + D_notch - P + residual`
//!
//! with `D_pair`, `D_notch` the energy dissipated by the pair and notch dashpots
//! and `P` the energy the notch rule created where a centre changed region (MODEL.md's
//! channel partition is not conservative), all summed every step by
//! [`crate::engine::simulation::Tally`]; the residual is the integrator's error,
//! `O(dt^2)` (and, in frictional scenes, the tangential dissipation, which is not
//! summed). The work of the contact forces on the
//! cruiser, `W_C`, says how much of the energy passed through the cruiser; its
//! peak kinetic energy, how much it held at once.

use crate::engine::forces::Energies;
use crate::engine::simulation::Tally;

/// Potential energy by term.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Terms {
    /// Particle-particle springs.
    pub pair: f64,
    /// Particle-box wall springs.
    pub wall: f64,
    /// Particle-cruiser body springs.
    pub body: f64,
    /// Particle-notch wall springs.
    pub notch: f64,
    /// Gravity.
    pub gravity: f64,
    /// Tangential (friction) springs; 0 in frictionless scenes.
    pub tangential: f64,
}

impl Terms {
    /// `b - a`, term by term (the potential terms of two energy evaluations).
    pub fn change(a: &Energies, b: &Energies) -> Self {
        Self {
            pair: b.pair - a.pair,
            wall: b.wall - a.wall,
            body: b.cruiser - a.cruiser,
            notch: b.notch - a.notch,
            gravity: b.gravity - a.gravity,
            tangential: b.tangential - a.tangential,
        }
    }

    /// Sum of the terms.
    pub fn total(&self) -> f64 {
        self.pair + self.wall + self.body + self.notch + self.gravity + self.tangential
    }

    /// The elastic part (everything but gravity).
    pub fn elastic(&self) -> f64 {
        self.total() - self.gravity
    }
}

/// The budget of one ejection (all energies in `eps`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnergyBudget {
    /// Configuration index.
    pub configuration: u32,
    /// Shift parameter.
    pub delta: f64,
    /// Ejection number `N`.
    pub ejection: u32,
    /// Particles shifted (`n`).
    pub ejected: usize,
    /// Shifted grains that landed overlapping another grain.
    pub landed_on_grains: usize,
    /// Potential energy change at the shift, by term (`V` after minus before).
    pub shift: Terms,
    /// Kinetic energy at the start of the relaxation (the shift keeps velocities).
    pub kinetic_start: f64,
    /// Kinetic energy at its end.
    pub kinetic_end: f64,
    /// Potential energy change over the relaxation, by term (end minus start).
    pub change: Terms,
    /// Energy dissipated over the relaxation.
    pub dissipated: Tally,
    /// The running sums at the end of phase I (cumulative from the shift).
    pub at_phase_i: Tally,
    /// The running sums at the end of phase II.
    pub at_phase_ii: Tally,
    /// Peak kinetic energy of the cruiser along the heading, `m_C v_peak^2 / 2`.
    pub cruiser_peak_kinetic: f64,
}

/// Column names of the budget CSV (documented in the README).
pub const BUDGET_HEADER: &str = "configuration,delta,ejection,ejected,landed_on_grains,shift_pair,shift_wall,shift_body,shift_notch,shift_gravity,shift_tangential,shift_total,kinetic_start,kinetic_end,change_pair,change_wall,change_body,change_notch,change_gravity,change_tangential,dissipated_pair,dissipated_notch,partition,cruiser_work,cruiser_work_positive,cruiser_peak_kinetic,dissipated_pair_i,dissipated_notch_i,cruiser_work_i,dissipated_pair_ii,dissipated_notch_ii,cruiser_work_ii,residual";

impl EnergyBudget {
    /// The closure residual: `(K + V)(start) - (K + V)(end) - D_pair - D_notch + P`.
    pub fn residual(&self) -> f64 {
        (self.kinetic_start - self.kinetic_end)
            - self.change.total()
            - self.dissipated.pair
            - self.dissipated.notch
            + self.dissipated.partition
    }

    /// The shift energy still stored as springs at the end, relative to before
    /// the shift: `E_shift,elastic + change_elastic`.
    pub fn elastic_left(&self) -> f64 {
        self.shift.elastic() + self.change.elastic()
    }

    /// One CSV row (no newline), columns of [`BUDGET_HEADER`].
    pub fn csv_row(&self) -> String {
        let t = |t: &Terms| [t.pair, t.wall, t.body, t.notch, t.gravity, t.tangential];
        let mut v: Vec<String> = vec![
            self.configuration.to_string(),
            self.delta.to_string(),
            self.ejection.to_string(),
            self.ejected.to_string(),
            self.landed_on_grains.to_string(),
        ];
        v.extend(t(&self.shift).iter().map(f64::to_string));
        v.push(self.shift.total().to_string());
        v.push(self.kinetic_start.to_string());
        v.push(self.kinetic_end.to_string());
        v.extend(t(&self.change).iter().map(f64::to_string));
        let d = &self.dissipated;
        for x in [
            d.pair,
            d.notch,
            d.partition,
            d.cruiser_work,
            d.cruiser_work_positive,
            self.cruiser_peak_kinetic,
        ] {
            v.push(x.to_string());
        }
        for p in [&self.at_phase_i, &self.at_phase_ii] {
            for x in [p.pair, p.notch, p.cruiser_work] {
                v.push(x.to_string());
            }
        }
        v.push(self.residual().to_string());
        v.join(",")
    }

    /// Parse a row written by [`EnergyBudget::csv_row`].
    pub fn parse(row: &str) -> Option<Self> {
        let f: Vec<&str> = row.trim().split(',').collect();
        if f.len() != BUDGET_HEADER.split(',').count() {
            return None;
        }
        let x = |k: usize| f[k].parse::<f64>().ok();
        let terms = |k: usize| -> Option<Terms> {
            Some(Terms {
                pair: x(k)?,
                wall: x(k + 1)?,
                body: x(k + 2)?,
                notch: x(k + 3)?,
                gravity: x(k + 4)?,
                tangential: x(k + 5)?,
            })
        };
        let tally = |k: usize| -> Option<Tally> {
            Some(Tally {
                pair: x(k)?,
                notch: x(k + 1)?,
                cruiser_work: x(k + 2)?,
                cruiser_work_positive: 0.0,
                partition: 0.0,
            })
        };
        Some(Self {
            configuration: f[0].parse().ok()?,
            delta: x(1)?,
            ejection: f[2].parse().ok()?,
            ejected: f[3].parse().ok()?,
            landed_on_grains: f[4].parse().ok()?,
            shift: terms(5)?,
            kinetic_start: x(12)?,
            kinetic_end: x(13)?,
            change: terms(14)?,
            dissipated: Tally {
                pair: x(20)?,
                notch: x(21)?,
                partition: x(22)?,
                cruiser_work: x(23)?,
                cruiser_work_positive: x(24)?,
            },
            cruiser_peak_kinetic: x(25)?,
            at_phase_i: tally(26)?,
            at_phase_ii: tally(29)?,
        })
    }
}

/// Per-delta means of the budgets with `n > 0`, and their standard errors over
/// configurations (each configuration's mean first: its ejections are correlated).
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetStats {
    /// Shift parameter.
    pub delta: f64,
    /// Configurations contributing.
    pub configurations: usize,
    /// Ejections with `n > 0` contributing.
    pub ejections: usize,
    /// `(name, mean per ejection, standard error over configurations)`.
    pub columns: Vec<(&'static str, f64, f64)>,
}

/// The quantities [`budget_stats`] averages, by name, from one budget.
pub fn budget_quantities(b: &EnergyBudget) -> Vec<(&'static str, f64)> {
    let d = &b.dissipated;
    vec![
        ("shift_total", b.shift.total()),
        ("shift_body", b.shift.body),
        ("shift_pair", b.shift.pair),
        ("shift_gravity", b.shift.gravity),
        ("landed_on_grains", b.landed_on_grains as f64),
        ("dissipated_pair", d.pair),
        ("dissipated_notch", d.notch),
        ("partition", d.partition),
        ("dissipated_pair_i", b.at_phase_i.pair),
        ("dissipated_pair_ii", b.at_phase_ii.pair),
        ("cruiser_work", d.cruiser_work),
        ("cruiser_work_positive", d.cruiser_work_positive),
        ("cruiser_work_i", b.at_phase_i.cruiser_work),
        ("cruiser_peak_kinetic", b.cruiser_peak_kinetic),
        ("elastic_left", b.elastic_left()),
        ("change_gravity", b.change.gravity),
        ("residual", b.residual()),
    ]
}

/// Per delta: the mean of every [`budget_quantities`] over the ejections with
/// `n > 0`, with the standard error of the configuration means.
pub fn budget_stats(rows: &[EnergyBudget], deltas: &[f64]) -> Vec<BudgetStats> {
    let mut out = Vec::new();
    for &delta in deltas {
        let sel: Vec<&EnergyBudget> = rows
            .iter()
            .filter(|b| b.delta == delta && b.ejected > 0)
            .collect();
        if sel.is_empty() {
            continue;
        }
        let mut configs: Vec<u32> = sel.iter().map(|b| b.configuration).collect();
        configs.sort_unstable();
        configs.dedup();
        let names: Vec<&'static str> = budget_quantities(sel[0]).iter().map(|q| q.0).collect();
        let mut columns = Vec::new();
        for (k, name) in names.iter().enumerate() {
            let all: Vec<f64> = sel.iter().map(|b| budget_quantities(b)[k].1).collect();
            let mean = all.iter().sum::<f64>() / all.len() as f64;
            let per_config: Vec<f64> = configs
                .iter()
                .map(|&c| {
                    let v: Vec<f64> = sel
                        .iter()
                        .filter(|b| b.configuration == c)
                        .map(|b| budget_quantities(b)[k].1)
                        .collect();
                    v.iter().sum::<f64>() / v.len() as f64
                })
                .collect();
            columns.push((*name, mean, standard_error(&per_config)));
        }
        out.push(BudgetStats {
            delta,
            configurations: configs.len(),
            ejections: sel.len(),
            columns,
        });
    }
    out
}

/// Standard error of the mean of `v` (0 for fewer than two values).
pub fn standard_error(v: &[f64]) -> f64 {
    let n = v.len();
    if n < 2 {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64;
    (var / n as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(config: u32, delta: f64, shift_body: f64) -> EnergyBudget {
        EnergyBudget {
            configuration: config,
            delta,
            ejection: 3,
            ejected: 2,
            landed_on_grains: 1,
            shift: Terms {
                body: shift_body,
                pair: 0.25,
                gravity: -1e-3,
                ..Terms::default()
            },
            kinetic_start: 1e-6,
            kinetic_end: 2e-7,
            change: Terms {
                body: -shift_body,
                pair: -0.125,
                wall: 0.5,
                gravity: 2e-3,
                ..Terms::default()
            },
            dissipated: Tally {
                pair: 0.375,
                notch: 0.0625,
                cruiser_work: 1e-5,
                cruiser_work_positive: 0.03,
                partition: 0.0078125,
            },
            at_phase_i: Tally {
                pair: 0.1,
                notch: 0.01,
                cruiser_work: 0.02,
                cruiser_work_positive: 0.0,
                partition: 0.0,
            },
            at_phase_ii: Tally {
                pair: 0.2,
                notch: 0.02,
                cruiser_work: 0.001,
                cruiser_work_positive: 0.0,
                partition: 0.0,
            },
            cruiser_peak_kinetic: 0.025,
        }
    }

    #[test]
    fn residual_is_what_the_balance_leaves() {
        let b = sample(0, 0.5, 1.0);
        // (K_start - K_end) - dV - D + P, dV = -1 (body) - 0.125 + 0.5 + 0.002.
        let want = 8e-7 - (-1.0 - 0.125 + 0.5 + 2e-3) - 0.4375 + 0.0078125;
        assert!((b.residual() - want).abs() < 1e-15, "{}", b.residual());
        // Elastic energy left of the shift's: shift 1.25 + change 0.375 - 1.
        assert!((b.elastic_left() - (1.25 - 1.0 - 0.125 + 0.5)).abs() < 1e-15);
    }

    #[test]
    fn csv_round_trip_keeps_every_number() {
        let b = sample(4, 3.5, 0.0975);
        let row = b.csv_row();
        assert_eq!(row.split(',').count(), BUDGET_HEADER.split(',').count());
        let back = EnergyBudget::parse(&row).expect("parses");
        // `at_phase_*` keep three of the four sums; everything else round-trips.
        let mut want = b.clone();
        want.at_phase_i.cruiser_work_positive = 0.0;
        want.at_phase_ii.cruiser_work_positive = 0.0;
        assert_eq!(back, want);
        assert_eq!(
            row.split(',').next_back().unwrap().parse::<f64>().unwrap(),
            b.residual()
        );
        assert!(EnergyBudget::parse("1,2,3").is_none());
    }

    #[test]
    fn stats_average_per_delta_with_configuration_errors() {
        let mut rows = vec![
            sample(0, 0.5, 1.0),
            sample(0, 0.5, 3.0),
            sample(1, 0.5, 5.0),
            sample(0, 2.0, 1.0),
        ];
        let mut empty = sample(1, 0.5, 100.0);
        empty.ejected = 0;
        rows.push(empty);
        let s = budget_stats(&rows, &[0.5, 2.0, 3.5]);
        assert_eq!(s.len(), 2, "no rows at delta 3.5");
        assert_eq!((s[0].configurations, s[0].ejections), (2, 3));
        let body = s[0].columns.iter().find(|c| c.0 == "shift_body").unwrap();
        // Mean over the three ejections with n > 0; configuration means 2 and 5.
        assert!((body.1 - 3.0).abs() < 1e-15);
        assert!((body.2 - standard_error(&[2.0, 5.0])).abs() < 1e-15);
        assert!((standard_error(&[2.0, 5.0]) - 1.5).abs() < 1e-15);
    }
}
