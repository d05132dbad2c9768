//! The record of one ejection and the ensemble statistics over configurations.

/// The summary of one ejection.
#[derive(Debug, Clone, PartialEq)]
pub struct EjectionSummary {
    /// Configuration index.
    pub configuration: u32,
    /// Shift parameter.
    pub delta: f64,
    /// Ejection number `N` (from 1).
    pub ejection: u32,
    /// Particles ejected (`n`).
    pub ejected: usize,
    /// `(X_C - X_C^0) . e / d_s` after the relaxation.
    pub displacement: f64,
    /// Displacement gained in this ejection.
    pub step_displacement: f64,
    /// Relaxation time.
    pub relax_time: f64,
    /// Relaxation steps.
    pub relax_steps: u64,
    /// Whether `eta < tolerance` was reached.
    pub converged: bool,
    /// Final `eta`.
    pub eta: f64,
    /// Peak velocity along `e` during the relaxation.
    pub peak_velocity: f64,
    /// Time of the peak velocity (since the shift).
    pub peak_time: f64,
    /// End of phase I by the scene's `output.phase_rule` (see [`crate::analysis::phases`]).
    pub phase_i_end: f64,
    /// End of phase I by the contact rule: no ejected particle touches the cruiser.
    pub phase_i_end_contact: f64,
    /// End of phase II: the velocity along `e` first drops to zero or below.
    pub phase_ii_end: f64,
    /// Displacement gained in phases I, II, III.
    pub gained: [f64; 3],
}

/// Column names of the summary CSV (documented in the README).
pub const SUMMARY_HEADER: &str = "configuration,delta,ejection,ejected,displacement,step_displacement,relax_time,relax_steps,converged,eta,peak_velocity,peak_time,phase_i_end,phase_i_end_contact,phase_ii_end,gained_i,gained_ii,gained_iii";

impl EjectionSummary {
    /// One CSV row (no newline).
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.configuration,
            self.delta,
            self.ejection,
            self.ejected,
            self.displacement,
            self.step_displacement,
            self.relax_time,
            self.relax_steps,
            self.converged,
            self.eta,
            self.peak_velocity,
            self.peak_time,
            self.phase_i_end,
            self.phase_i_end_contact,
            self.phase_ii_end,
            self.gained[0],
            self.gained[1],
            self.gained[2]
        )
    }

    /// Parse a row written by [`EjectionSummary::csv_row`].
    pub fn parse(row: &str) -> Option<Self> {
        let f: Vec<&str> = row.trim().split(',').collect();
        if f.len() != 18 {
            return None;
        }
        let x = |k: usize| f[k].parse::<f64>().ok();
        Some(Self {
            configuration: f[0].parse().ok()?,
            delta: x(1)?,
            ejection: f[2].parse().ok()?,
            ejected: f[3].parse().ok()?,
            displacement: x(4)?,
            step_displacement: x(5)?,
            relax_time: x(6)?,
            relax_steps: f[7].parse().ok()?,
            converged: f[8].parse().ok()?,
            eta: x(9)?,
            peak_velocity: x(10)?,
            peak_time: x(11)?,
            phase_i_end: x(12)?,
            phase_i_end_contact: x(13)?,
            phase_ii_end: x(14)?,
            gained: [x(15)?, x(16)?, x(17)?],
        })
    }
}

/// Ensemble statistics at one `(delta, N)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NStats {
    /// Shift parameter.
    pub delta: f64,
    /// Ejection number.
    pub ejection: u32,
    /// Configurations contributing.
    pub count: usize,
    /// Mean displacement.
    pub mean_displacement: f64,
    /// Standard deviation of the displacement over configurations.
    pub std_displacement: f64,
    /// Mean number ejected.
    pub mean_ejected: f64,
    /// Standard deviation of the number ejected.
    pub std_ejected: f64,
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

/// Per `(delta, N)` over the rows given: mean and standard deviation of the
/// displacement and of `n`, and the number of configurations; `(delta, N)` with
/// no row is left out.
pub fn ensemble_stats(rows: &[EjectionSummary], deltas: &[f64], ejections: u32) -> Vec<NStats> {
    let mut stats = Vec::new();
    for &d in deltas {
        for n in 1..=ejections {
            let sel: Vec<&EjectionSummary> = rows
                .iter()
                .filter(|s| s.delta == d && s.ejection == n)
                .collect();
            if sel.is_empty() {
                continue;
            }
            let (md, sd) = mean_std(&sel.iter().map(|s| s.displacement).collect::<Vec<_>>());
            let (mn, sn) = mean_std(&sel.iter().map(|s| s.ejected as f64).collect::<Vec<_>>());
            stats.push(NStats {
                delta: d,
                ejection: n,
                count: sel.len(),
                mean_displacement: md,
                std_displacement: sd,
                mean_ejected: mn,
                std_ejected: sn,
            });
        }
    }
    stats
}
